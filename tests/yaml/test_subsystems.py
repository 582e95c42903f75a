"""Subsystems in diagram files: inline and in files of their own, nested, parameterized,
their inner names scoped in records, plots, --set, results and metadata."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram, load_subsystem
from blocks.engine.members import Members
from blocks.engine.simulator import Simulator

#: y = k·u + bias (a gain then a sum with a constant): a subsystem file with parameters.
AFFINE = """\
name: affine
parameters:
  k: 2.0           # the gain
  bias: 3 * k      # a default of an earlier parameter
  n: 1             # the width
inputs:
  u: {to: gain.u, width: n, unit: m}
outputs:
  y: {from: add.y, unit: m}
blocks:
  gain: {type: gain, K: k, width: n}
  offset: {type: constant, value: bias}
  add: {type: sum, signs: "++", width: n}
connections:
  - gain.y -> add.u1
  - offset.y -> add.u2
"""


def write(folder: Path, files: dict[str, str]) -> Path:
    """Write each file (its text dedented); the first is the diagram to load."""
    for name, text in files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return folder / next(iter(files))


def run(path: Path, **options):
    loaded = load_diagram(path, **options)
    return loaded, Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)


def test_a_file_subsystem_with_parameters_passed_and_defaulted(tmp_path):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 0.1
            duration: 0.2
            parameters: {g: 5.0}
            blocks:
              source: {type: constant, value: 1.5}
              passed: {type: subsystem, file: parts/affine.yaml, parameters: {k: 2 * g}}
              defaulted: {type: subsystem, file: parts/affine.yaml}
            connections:
              - source.y -> passed.u, defaulted.u
            record: [passed.y, defaulted.y, passed.gain.y]
            """,
            "parts/affine.yaml": AFFINE,
        },
    )
    loaded, results = run(path)
    assert np.all(results["passed.y"] == 1.5 * 10.0 + 30.0)  # k = 2 g = 10, bias = 3 k
    assert np.all(results["defaulted.y"] == 1.5 * 2.0 + 6.0)
    assert np.all(results["passed.gain.y"] == 15.0)
    assert loaded.subsystem_parameters == {
        "passed.k": 10.0,
        "passed.bias": 30.0,
        "passed.n": 1,
        "defaulted.k": 2.0,
        "defaulted.bias": 6.0,
        "defaulted.n": 1,
    }
    assert loaded.metadata()["subsystem_parameters"]["passed.bias"] == 30.0
    assert results.metadata["units"]["passed.y"] == "m"
    assert str((tmp_path / "parts" / "affine.yaml").resolve()) in loaded.files
    assert loaded.locations["passed.gain"].endswith("parts/affine.yaml:11:3")
    assert loaded.locations["passed"].endswith("top.yaml:6:3")
    assert not loaded.warnings


def test_an_inline_subsystem_sees_the_parameters_around_it(tmp_path):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 1.0
            duration: 1.0
            parameters: {k: 4.0}
            blocks:
              source: {type: constant, value: 1.0}
              scaled:
                type: subsystem
                parameters: {twice: 2 * k}
                inputs: {u: g.u}
                outputs: {y: g.y}
                blocks:
                  g: {type: gain, K: twice}
            connections: [source.y -> scaled.u]
            record: [scaled.y]
            """
        },
    )
    loaded, results = run(path)
    assert np.all(results["scaled.y"] == 8.0)
    assert not loaded.warnings  # k is used (inside), and so is twice


def test_three_deep_file_inline_file_with_scoped_set_record_and_plots(tmp_path):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 1.0
            duration: 1.0
            blocks:
              source: {type: constant, value: 1.0}
              outer: {type: subsystem, file: outer.yaml}
            connections: [source.y -> outer.u]
            record: [outer.y]
            plots:
              - title: deep
                signals: ["outer.middle.inner.gain.y[0]", outer.middle.y]
            """,
            "outer.yaml": """\
            inputs: {u: middle.u}
            outputs: {y: middle.y}
            blocks:
              middle:
                type: subsystem
                inputs: {u: inner.u}
                outputs: {y: inner.y}
                blocks:
                  inner: {type: subsystem, file: affine.yaml, parameters: {k: 7}}
            """,
            "affine.yaml": AFFINE,
        },
    )
    loaded, results = run(path)
    assert np.all(results["outer.y"] == 7.0 + 21.0)
    assert set(results.signals) == {"outer.y", "outer.middle.inner.gain.y", "outer.middle.y"}
    assert loaded.plots[0]["axes"][0]["signals"][0]["name"] == "outer.middle.inner.gain.y"
    assert "outer.middle.inner.add" in loaded.diagram.blocks
    level = loaded.diagram.hierarchy.find("outer.middle.inner")
    assert level.label == "affine" and "outer.middle.inner.gain" in level.blocks
    # --set reaches a block three levels down, and a parameter a subsystem passes
    _, results = run(path, overrides={"outer.middle.inner.gain.K": "100"})
    assert np.all(results["outer.y"] == 100.0 + 21.0)
    _, results = run(path, overrides={"outer.middle.inner.k": 3})
    assert np.all(results["outer.y"] == 3.0 + 9.0)


def test_scoped_set_on_the_command_line(tmp_path, monkeypatch, capsys):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 1.0
            duration: 1.0
            blocks:
              source: {type: constant, value: 1.0}
              a: {type: subsystem, file: affine.yaml}
            connections: [source.y -> a.u]
            record: [a.y]
            """,
            "affine.yaml": AFFINE,
        },
    )
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(path), "--set", "a.gain.K=10", "--set", "a.bias=1", "--out", "r"]) == 0
    from blocks.engine.results import Results

    results = Results.load(tmp_path / "r")
    assert np.all(results["a.y"] == 11.0)
    capsys.readouterr()
    assert main(["check", str(path), "--set", "a.gian.K=1"]) == 2
    assert "--set a.gian.K=1: no block called 'gian'; did you mean gain?" in capsys.readouterr().err


def test_members_through_a_subsystem_parameter(tmp_path):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 1.0
            duration: 2.0
            parameters: {gain: 1.0}
            blocks:
              source: {type: constant, value: 1.0}
              a: {type: subsystem, file: affine.yaml, parameters: {k: gain, bias: 0.5}}
            connections: [source.y -> a.u]
            record: [a.gain.y]
            """,
            "affine.yaml": AFFINE,
        },
    )
    # a value per member passes through (an expression of one does not: bias is given)
    for override in ({"gain": Members([1.0, 2.0, 5.0])}, {"a.k": Members([1.0, 2.0, 5.0])}):
        loaded = load_diagram(path, overrides=override)
        sim = Simulator(loaded.diagram, base_step=1.0, engine="interpreted")
        results = sim.run(2.0)
        assert results["a.gain.y"].shape == (3, 3, 1)
        for i, k in enumerate([1.0, 2.0, 5.0]):
            alone = run(path, overrides={"a.k": k})[1]
            np.testing.assert_array_equal(results["a.gain.y"][i], alone["a.gain.y"])


def test_a_sweep_through_a_subsystem_parameter(tmp_path):
    from blocks.sweep.chunk import run_chunk
    from blocks.sweep.plan import plan_sweep

    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 1.0
            duration: 2.0
            blocks:
              source: {type: constant, value: 1.0}
              a: {type: subsystem, file: affine.yaml, parameters: {bias: 3.0}}
            connections: [source.y -> a.u]
            sweep:
              parameters: {a.k: [1.0, 2.0, 4.0]}
              metrics: {out: "final(a.y)", inner: "max(a.gain.y)"}
            """,
            "affine.yaml": AFFINE,
        },
    )
    plan = plan_sweep(path, engine="interpreted")
    assert list(plan.spec.names) == ["a.k"] and not plan.structural
    results = [run_chunk(task) for task in plan.tasks]
    assert all(e is None for r in results for e in r.errors)
    out = np.concatenate([r.metrics["out"] for r in results])
    np.testing.assert_array_equal(out, [1.0 + 3.0, 2.0 + 3.0, 4.0 + 3.0])
    inner = np.concatenate([r.metrics["inner"] for r in results])
    np.testing.assert_array_equal(inner, [1.0, 2.0, 4.0])


def test_load_subsystem_gives_a_block_for_python(tmp_path):
    from blocks import Diagram
    from blocks.library import Constant

    path = write(tmp_path, {"affine.yaml": AFFINE})
    sub = load_subsystem(path, parameters={"k": 4.0, "bias": "1 + 1"})
    assert sub.label == "affine" and sub.parameters_given["bias"] == 2
    assert [p.name for p in sub.input_ports] == ["u"] and sub.output_port("y").unit == "m"
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("a", sub)
    d.connect("c.y", "a.u")
    d.record("a.y", "a.gain.y")
    results = Simulator(d, base_step=1.0).run(1.0)
    assert np.all(results["a.y"] == 6.0) and np.all(results["a.gain.y"] == 4.0)
    with pytest.raises(Exception, match="has no parameter 'kk'; did you mean k"):
        load_subsystem(path, parameters={"kk": 1.0})


def test_a_diagram_with_subsystems_saves_them_inline_and_loads_back(tmp_path):
    from blocks import Diagram
    from blocks.diagram_file.save import save_diagram
    from blocks.library import Constant

    path = write(tmp_path, {"affine.yaml": AFFINE})
    d = Diagram("python")
    d.add("c", Constant(1.0))
    d.add("a", load_subsystem(path, parameters={"k": 4.0}))
    d.connect("c.y", "a.u")
    d.record("a.y", "a.gain.y")
    for diagram in (d, Simulator(d, base_step=1.0).diagram):  # as built, and flattened
        saved = save_diagram(diagram, tmp_path / "saved.yaml", base_step=1.0, duration=2.0)
        again = load_diagram(saved)
        assert list(again.diagram.blocks) == ["c", "a.gain", "a.offset", "a.add", "recorder"]
        assert again.diagram.hierarchy.find("a").inputs["u"].unit == "m"
        results = Simulator(again.diagram, base_step=1.0).run(2.0)
        assert np.all(results["a.y"] == 4.0 + 12.0) and np.all(results["a.gain.y"] == 4.0)
