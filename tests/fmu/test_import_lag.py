"""The block type ``fmu`` on hand-written C FMUs (FMI 2.0 and 3.0, co-simulation, model exchange).

The lag T y' = k u - y under a unit step has the closed form
y(t) = k (1 - exp(-t / T)); e = k u - y feeds u through, y does not.
"""

from __future__ import annotations

import gc
import math
import os
import tempfile
from pathlib import Path

import pytest

from blocks.engine import Diagram, Simulator
from blocks.errors import AlgebraicLoopError, BlockFailure
from blocks.library import Constant, Gain, Sum
from blocks.library.registry import block_class
from fmu.block import FMUBlock

T, K, DT = 0.25, 2.0, 0.01


def lag_diagram(path: Path, **options) -> Diagram:
    d = Diagram()
    d.add("u", Constant(1.0))
    d.add("lag", FMUBlock(str(path), dt=DT, start_values={"T": T, "k": K}, **options))
    d.connect("u.y", "lag.u")
    d.record("lag.y", "lag.e")
    return d


@pytest.fixture
def lag_fmu(any_lag_fmu):
    """Every test here runs on the FMI 2.0 and on the FMI 3.0 lag."""
    return any_lag_fmu


def closed_form(t: float) -> float:
    return K * (1.0 - math.exp(-t / T))


def test_registered_as_block_type_fmu():
    assert block_class("fmu") is FMUBlock


def test_ports_units_and_feedthrough_come_from_the_model_description(lag_fmu):
    block = FMUBlock(str(lag_fmu), dt=DT)
    assert [p.name for p in block.input_ports] == ["u"]
    assert [p.name for p in block.output_ports] == ["y", "e"]
    assert block.output_port("e").description == "k u - y"
    assert block.feedthrough_map == {"y": frozenset(), "e": frozenset({"u"})}
    assert block.sample_time.period == DT
    block.close()


def test_co_simulation_matches_the_closed_form(lag_fmu):
    results = Simulator(lag_diagram(lag_fmu)).run(1.0)
    y = results["lag.y"][:, 0]
    assert max(abs(a - closed_form(t)) for t, a in zip(results.t, y, strict=True)) < 1e-12
    e = results["lag.e"][:, 0]
    assert max(abs(K - a - b) for a, b in zip(y, e, strict=True)) < 1e-12


def test_model_exchange_rk4_matches_the_closed_form(lag_fmu):
    d = lag_diagram(lag_fmu, interface="ModelExchange", substeps=2)
    results = Simulator(d).run(1.0)
    err = max(
        abs(a - closed_form(t)) for t, a in zip(results.t, results["lag.y"][:, 0], strict=True)
    )
    # RK4 error for h = 5 ms, T = 0.25 s: about k (h/T)^5 / 120 per unit time constant.
    assert 1e-13 < err < 1e-8


def test_a_second_run_starts_the_fmu_afresh(lag_fmu):
    sim = Simulator(lag_diagram(lag_fmu))
    first = sim.run(0.5)["lag.y"]
    second = sim.run(0.5)["lag.y"]
    assert (first == second).all()


def test_an_old_state_is_refused_clearly(lag_fmu):
    sim = Simulator(lag_diagram(lag_fmu))
    state = sim.initial_state()
    sim.advance(state, 5)
    old = sim.initial_state()
    sim.advance(old, 1)
    # The FMU restarted at step 0 for `old`: `state` is stale now.
    with pytest.raises(BlockFailure, match="block 'lag'.*runs forwards only") as failure:
        sim.advance(state, 6)
    assert failure.value.block == "lag"


def test_no_declared_dependency_means_no_false_algebraic_loop(lag_fmu):
    # u -> lag -> y -> (1 - y) -> u is a loop through the state only: allowed.
    d = Diagram()
    d.add("one", Constant(1.0))
    d.add("lag", FMUBlock(str(lag_fmu), dt=DT, outputs=["y"], start_values={"T": T, "k": 1.0}))
    d.add("err", Sum("+-"))
    d.connect("one.y", "err.u1")
    d.connect("lag.y", "err.u2")
    d.connect("err.y", "lag.u")
    d.record("lag.y")
    y = Simulator(d).run(1.0)["lag.y"][:, 0]
    # Discrete loop: y[n+1] = u[n] + (y[n] - u[n]) a, u[n] = 1 - y[n], a = exp(-dt/T).
    a, ref = math.exp(-DT / T), [0.0]
    for _ in range(len(y) - 1):
        u = 1.0 - ref[-1]
        ref.append(u + (ref[-1] - u) * a)
    assert max(abs(p - q) for p, q in zip(y, ref, strict=True)) < 1e-12


def test_the_declared_feedthrough_output_closes_a_real_loop(lag_fmu):
    d = Diagram()
    d.add("lag", FMUBlock(str(lag_fmu), dt=DT, outputs=["e"]))
    d.add("g", Gain(0.5))
    d.connect("lag.e", "g.u")
    d.connect("g.y", "lag.u")
    with pytest.raises(AlgebraicLoopError, match=r"lag\.u -> lag\.e"):
        Simulator(d)


def test_vector_ports_by_mapping(lag_fmu):
    block = FMUBlock(str(lag_fmu), dt=DT, outputs={"both": ["y", "e"]})
    assert [(p.name, p.width) for p in block.output_ports] == [("both", 2)]
    block.close()


@pytest.mark.parametrize("isolate", [False, True], ids=["in-process", "isolated"])
def test_nothing_is_left_in_the_temporary_folder(lag_fmu, tmp_path, monkeypatch, isolate):
    private = tmp_path / "tmpdir"
    private.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    block = FMUBlock(str(lag_fmu), dt=DT, isolate=isolate)
    assert list(private.iterdir()) == []  # making the block unpacks nothing
    block.prepare()
    owner = block._run.process.pid if isolate else os.getpid()  # who unpacked it
    assert (
        [p.name for p in private.iterdir()]
        == [p.name for p in private.glob(f"blocks-fmu-{owner}-*")]
        != []
    )
    Simulator(lag_diagram(lag_fmu, isolate=isolate)).run(0.1)
    block.close()
    gc.collect()
    assert list(private.iterdir()) == []


def test_a_closed_block_says_so(lag_fmu):
    d = lag_diagram(lag_fmu)
    d.blocks["lag"].close()
    with pytest.raises(BlockFailure, match="the block was closed"):
        Simulator(d).run(0.1)
