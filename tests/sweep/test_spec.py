"""The sweep description: the `sweep:` section and `--set` dimensions, their mistakes located;
grids, samples and their product."""

from __future__ import annotations

import numpy as np
import pytest

from blocks.diagram_file import DiagramFileError, load_text
from blocks.errors import DiagramError
from blocks.sweep.plan import plan_sweep
from blocks.sweep.spec import Distribution, Grid, Samples, SweepSpec, read_dimension

from .helpers import BLOWUP, PID

HEAD = """\
base_step: 0.01
duration: 0.5
parameters:
  a: 0.5
  x: [1, 2]
blocks:
  one: {type: constant, value: 1.0}
  add: {type: sum, signs: "++"}
  gain: {type: gain, K: a}
  delay: {type: unit_delay}
connections:
  - one.y -> add.u1
  - gain.y -> add.u2
  - add.y -> delay.u
  - delay.y -> gain.u
"""


def mistakes(sweep: str) -> list[str]:
    with pytest.raises(DiagramFileError) as caught:
        load_text(HEAD + sweep, "d.yaml")
    return [str(e) for e in caught.value.errors]


def test_the_section_reads_into_a_spec():
    file = load_text(
        HEAD
        + """\
sweep:
  parameters:
    a: {linspace: [0.1, 0.5, 5]}
    gain.K: [1, 2]
    one.value: {uniform: [0, 1]}
  samples: {n: 8, method: lhs, seed: 3}
  metrics: {last: "final(delay.y) * a"}
  keep: [delay.y]
  decimate: 5
  chunk: 16
""",
        "d.yaml",
    )
    spec = file.sweep
    assert [g.name for g in spec.grids] == ["a", "gain.K"]
    assert spec.grids[0].values == pytest.approx((0.1, 0.2, 0.3, 0.4, 0.5))
    assert spec.distributions == (Distribution("one.value", "uniform", 0.0, 1.0),)
    assert spec.samples == Samples(8, "lhs", 3)
    assert dict(spec.metrics) == {"last": "final(delay.y) * a"}
    assert (spec.keep, spec.decimate, spec.chunk, spec.members) == (("delay.y",), 5, 16, 80)
    assert spec.grids[0].where == "d.yaml:18:5"
    assert not [w for w in file.warnings if "'a'" in w]


def test_schema_mistakes_are_located():
    found = mistakes(
        """\
sweep:
  parameters:
    a: {linspac: [1, 2, 3]}
    gain.K: {linspace: [1, 2]}
    one.value: "1"
  samples: {n: 0, method: halton}
  decimate: 0
  chunks: 3
"""
    )
    assert found == [
        "d.yaml:18:9: unknown key 'linspac' in 'sweep', key 'parameters', key 'a'; did you mean "
        "'linspace'? (known keys: linspace, logspace, normal, uniform, values)",
        "d.yaml:19:24: 'sweep', key 'parameters', key 'gain.K', key 'linspace': linspace is "
        "[start, stop, count]",
        "d.yaml:20:16: 'sweep', key 'parameters', key 'one.value': a swept parameter is a list of "
        "values or one of {linspace: [a, b, n]}, {logspace: [a, b, n]}, {values: [...]}, "
        "{uniform: [lo, hi]}, {normal: [mean, sd]}, got '1'",
        "d.yaml:21:16: 'sweep', key 'samples', key 'n': 0 is less than the minimum of 1",
        "d.yaml:21:27: 'sweep', key 'samples', key 'method': the sampling method is one of "
        "random, lhs, sobol, got 'halton'",
        "d.yaml:22:13: 'sweep', key 'decimate': 0 is less than the minimum of 1",
        "d.yaml:23:3: unknown key 'chunks' in 'sweep'; did you mean 'chunk'? (known keys: chunk, "
        "decimate, keep, metrics, parameters, samples)",
    ]


def test_names_values_metrics_and_kept_signals_are_checked_at_their_lines():
    found = mistakes(
        """\
sweep:
  parameters:
    aa: [1, 2]
    gain.KK: [1]
    nope.K: [1]
    a: {linspace: [1, 2, 0.5]}
    one.value: {logspace: [100, 1000, 3]}
    gain.width: {normal: [1, -1]}
    delay.initial: [1, "2 * b"]
  samples: {n: 4}
  metrics:
    m1: max(abs(delay.y[3]))
    m2: final(delay.z) + 1
    m3: delay.y * 2
    m4: max(delay.y) * aq
    m5: rms(delay.y, 1)
    m6: final(delay.y) + x
    m7: max(delay.y) +
  keep: [delay.y, q.y]
"""
    )
    assert found == [
        "d.yaml:18:5: sweep: no parameter called 'aa'; did you mean a?; a block's parameter "
        "is block.param",
        "d.yaml:19:5: sweep gain.KK: gain has no parameter 'KK'; did you mean 'K'? "
        "(its parameters: K, width)",
        "d.yaml:20:5: sweep nope.K: no block called 'nope'",
        "d.yaml:21:26: sweep a: the count is a whole number from 1 to 100000000, got 0.5",
        "d.yaml:22:27: sweep one.value: logspace takes log10 exponents (10**start .. 10**stop), "
        "got 100 and 1000; for 100 .. 100000 write {logspace: [2, 5, n]}",
        "d.yaml:23:17: sweep gain.width: normal: the standard deviation must be positive, got -1",
        "d.yaml:24:24: sweep delay.initial: undefined name 'b' in '2 * b'",
        "d.yaml:27:17: metric 'm1': delay.y has width 1: component [3] does not exist "
        "(components are 0 to 0)",
        "d.yaml:28:15: metric 'm2': block 'delay': block type 'unit_delay' has no output port "
        "'z'; its outputs are y (1)",
        "d.yaml:29:9: metric 'm3': signal delay.y changes over the run: a metric reduces it to "
        "one number per member with max(...), min(...), final(...), mean(...), rms(...), "
        "integral(...) or first_time(...) (in 'delay.y * 2')",
        "d.yaml:30:24: metric 'm4': undefined name 'aq'; did you mean a? (a metric uses "
        "signals block.port[i], the time t and the diagram's parameters)",
        "d.yaml:31:9: metric 'm5': rms() takes a signal, or a signal and a window t0, t1 (s): "
        "1 or 3 arguments, got 2 (in 'rms(delay.y, 1)')",
        "d.yaml:32:26: metric 'm6': parameter 'x' is not a number: a metric uses numbers",
        "d.yaml:33:9: metric 'm7': invalid expression 'max(delay.y) +': invalid syntax",
        "d.yaml:34:19: keep: no block called 'q'",
    ]


def test_blocks_check_reports_the_sweep_section(tmp_path, capsys):
    from blocks.cli.main import main

    path = tmp_path / "d.yaml"
    path.write_text(HEAD + "sweep:\n  parameters: {aa: [1, 2]}\n  metrics: {m: final(delay.y)}\n")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:17:16: sweep: no parameter called 'aa'" in err


def test_grids_linspace_logspace_values():
    def read(raw):
        return read_dimension("k", raw, lambda v, _p: float(v)).values

    assert read({"linspace": [500, 2000, 4]}) == (500.0, 1000.0, 1500.0, 2000.0)
    assert read({"logspace": [2, 5, 4]}) == pytest.approx((1e2, 1e3, 1e4, 1e5))
    assert read({"values": [3, 1]}) == read([3, 1]) == (3.0, 1.0)


def test_samples_are_reproducible_and_in_bounds():
    uniform = Distribution("k", "uniform", 2.0, 3.0)
    normal = Distribution("m", "normal", 10.0, 0.5)
    for method in ("random", "lhs", "sobol"):
        spec = SweepSpec(distributions=(uniform, normal), samples=Samples(64, method, 7))
        first, again = spec.draw(), spec.draw()
        assert set(first) == {"k", "m"} and first["k"].shape == (64,)
        np.testing.assert_array_equal(first["k"], again["k"])
        assert np.all((first["k"] >= 2.0) & (first["k"] < 3.0)), method
        assert np.all(np.isfinite(first["m"])) and abs(first["m"].mean() - 10.0) < 0.3
        other = SweepSpec(distributions=(uniform,), samples=Samples(64, method, 8)).draw()
        assert not np.array_equal(other["k"], first["k"])
    lhs = SweepSpec(distributions=(uniform,), samples=Samples(16, "lhs", 1)).draw()["k"]
    assert sorted(np.floor((lhs - 2.0) * 16).astype(int)) == list(range(16))  # one per stratum


def test_the_sweep_is_the_product_of_grids_and_the_sample(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(
        HEAD
        + """\
sweep:
  parameters:
    a: [0.1, 0.2, 0.3]
    gain.K: [1, 2]
    one.value: {uniform: [0, 1]}
  samples: {n: 4, method: sobol, seed: 1}
  metrics: {last: final(delay.y)}
  chunk: 5
"""
    )
    plan = plan_sweep(path, engine="interpreted")
    assert plan.members == 24 and plan.dimensions == [("a", 3), ("gain.K", 2), ("sample", 4)]
    assert plan.structural == [] and plan.sampled == ["one.value"]
    a, k, v = (plan.coordinates[n] for n in ("a", "gain.K", "one.value"))
    assert list(a[::8]) == [0.1, 0.2, 0.3] and list(k[:8:4]) == [1.0, 2.0]
    np.testing.assert_array_equal(v[:4], v[4:8])  # the same sample at every grid point
    assert [(t.start, t.stop) for t in plan.tasks] == [
        (0, 5),
        (5, 10),
        (10, 15),
        (15, 20),
        (20, 24),
    ]
    np.testing.assert_array_equal(plan.tasks[1].values["gain.K"], k[5:10])


def test_set_makes_replaces_and_removes_dimensions():
    plan = plan_sweep(
        BLOWUP, sets=["a={logspace: [-2, -1, 3]}", "one.value=2"], engine="interpreted"
    )
    assert plan.dimensions == [("a", 3)]
    assert plan.coordinates["a"] == pytest.approx([0.01, 10**-1.5, 0.1])
    assert plan.tasks[0].overrides == {"one.value": "2"}
    fixed = plan_sweep(PID, sets={"limit.upper": "5"}, engine="interpreted")
    assert fixed.dimensions == [("reference.final", 4)]


def test_set_mistakes_are_located_at_the_option():
    with pytest.raises(DiagramFileError) as caught:
        plan_sweep(BLOWUP, sets=["b={linspace: [1, 2, 3]}", "gain.K={uniform: [2, 1]}"])
    assert [str(e) for e in caught.value.errors] == [
        "--set b={linspace: [1, 2, 3]}: sweep: no parameter called 'b'; a block's parameter "
        "is block.param",
        "--set gain.K={uniform: [2, 1]}: sweep gain.K: uniform: the low end must be below the "
        "high end, got 2, 1",
    ]


def test_a_structural_parameter_groups_the_members():
    plan = plan_sweep(PID, sets=["Kp={values: [2, 3]}"], engine="interpreted")
    assert plan.structural == ["Kp"] and plan.dimensions[0] == ("Kp", 2)
    assert [(t.start, t.stop, t.structural) for t in plan.tasks] == [
        (0, 4, {"Kp": 2.0}),
        (4, 8, {"Kp": 2.0}),
        (8, 12, {"Kp": 3.0}),
        (12, 16, {"Kp": 3.0}),
    ]
    assert "Kp" not in plan.tasks[0].values


def test_a_sampled_structural_parameter_is_refused(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(PID.read_text().replace("  chunk: 4", "  samples: {n: 4}\n  chunk: 4"))
    with pytest.raises(DiagramError, match="cannot take one value per member") as caught:
        plan_sweep(path, sets=["Kp={uniform: [2, 3]}"])
    assert caught.value.location == "--set Kp={uniform: [2, 3]}"


def test_grid_values_spec_dataclass():
    assert Grid("k", (1.0, 2.0)).size == 2
