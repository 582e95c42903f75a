"""``auto`` compiles when getting the compiled program costs less than it saves, and says so.

The choice weighs two estimates (blocks.engine.engines.COSTS): the cost of the compiled
program (loading it when it is cached, else compiling it, numba's start included when
numba is not running yet) and the saving of running compiled instead of on the python
engine (interpreted, for members). Both, and whether the program was cached, are in the
run's metadata. Each test has a cache folder of its own, so what is cached is known.
"""

from __future__ import annotations

import dataclasses

import pytest

from blocks import Diagram, Members, Simulator
from blocks.engine import engines
from blocks.engine.trace.diagram_trace import trace_plan
from blocks.library import Gain, Sine, Sum, UnitDelay

COSTS = engines.COSTS


def leaky_loop(gain: float | Members = 0.5) -> Diagram:
    """y[k+1] = gain·y[k] + sin(t): a few traced nodes, compiled in about a second."""
    d = Diagram("leaky")
    d.add("u", Sine(amplitude=1.0, frequency=1.0))
    d.add("sum", Sum("++"))
    d.add("g", Gain(gain))
    d.add("z", UnitDelay(dt=0.01))
    d.connect("u.y", "sum.u1")
    d.connect("z.y", "sum.u2")
    d.connect("sum.y", "g.u")
    d.connect("g.y", "z.u")
    d.record("z.y")
    return d


def nodes_of(d: Diagram) -> int:
    (program,) = trace_plan(Simulator(d, base_step=0.01, engine="python").plan).programs
    return len(program.program.nodes)


def first_compile_s(d: Diagram) -> float:
    """The estimated first compile of ``d``: the fixed part, the lines numba compiles and the
    distinct block programs compiled as functions of their own (numba_source.compile_work)."""
    from blocks.engine.trace.numba_source import compile_work

    lines, programs = compile_work(trace_plan(Simulator(d, base_step=0.01).plan))
    assert lines > 0
    return COSTS.compile_fixed + COSTS.compile_line * lines + COSTS.compile_program * programs


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    monkeypatch.setenv("BLOCKS_CACHE_DIR", str(folder))
    return folder


@pytest.fixture(params=[False, True], ids=["fresh process", "numba running"])
def numba_running(request, monkeypatch):
    """Whether the choice is made as in a fresh process (numba's start counted) or not."""
    monkeypatch.setattr(engines, "numba_running", lambda: request.param)
    return request.param


def ticks_saving(seconds: float, nodes: int) -> int:
    """The run length (ticks) whose estimated saving on the python engine is ``seconds``."""
    return int(seconds / ((COSTS.python_node_tick - COSTS.compiled_node_tick) * nodes)) + 1


def test_auto_compiles_when_it_pays_and_loads_from_the_cache_when_that_pays(cache, numba_running):
    nodes = nodes_of(leaky_loop())
    start = 0.0 if numba_running else COSTS.numba_start
    compile_s = first_compile_s(leaky_loop()) + start
    load_s = COSTS.load_cached + start

    # Not cached: a run that saves less than a compile costs runs on the python engine...
    short = Simulator(leaky_loop(), base_step=0.01).prepare(ticks_saving(0.9 * compile_s, nodes))
    assert short.name == "python"
    assert not short.estimate.cached
    assert short.estimate.compile_s == pytest.approx(compile_s)
    assert short.estimate.saving_s == pytest.approx(0.9 * compile_s, rel=1e-3)
    assert not list(cache.glob("tick_loop_*")), "nothing was compiled"
    # ...one that saves more is compiled (and kept),
    long = Simulator(leaky_loop(), base_step=0.01).prepare(ticks_saving(1.1 * compile_s, nodes))
    assert (long.name, long.cache_hit, long.estimate.cached) == ("compiled", False, False)
    # after which a run that saves more than loading costs loads it, other values included.
    ticks = ticks_saving(1.1 * load_s, nodes)
    warm = Simulator(leaky_loop(0.25), base_step=0.01).prepare(ticks)
    assert (warm.name, warm.cache_hit) == ("compiled", True)
    assert warm.estimate.cached and warm.estimate.compile_s == pytest.approx(load_s)
    assert warm.estimate.saving_s > warm.estimate.compile_s
    # One that saves less than loading costs still runs on the python engine.
    shorter = Simulator(leaky_loop(0.25), base_step=0.01).prepare(ticks_saving(0.9 * load_s, nodes))
    assert shorter.name == "python" and shorter.estimate.cached


def test_the_choice_and_both_estimates_are_in_the_run_s_metadata(cache):
    nodes = nodes_of(leaky_loop())
    meta = Simulator(leaky_loop(), base_step=0.01).run(1.0).metadata  # 101 ticks
    start = 0.0 if engines.numba_running() else COSTS.numba_start
    assert meta["engine"] == "python"
    assert meta["engine_estimates"] == {
        "program_cached": False,
        "compile_s": pytest.approx(first_compile_s(leaky_loop()) + start),
        "saving_s": pytest.approx(
            (COSTS.python_node_tick - COSTS.compiled_node_tick) * nodes * 101
        ),
    }
    # an engine asked for by name is not weighed
    named = Simulator(leaky_loop(), base_step=0.01, engine="python").run(1.0).metadata
    assert "engine_estimates" not in named


def test_a_members_run_weighs_the_interpreted_loop_it_would_run_on(cache, numba_running):
    nodes = nodes_of(leaky_loop(Members([0.1, 0.2, 0.3])))
    ticks = 50
    choice = Simulator(leaky_loop(Members([0.1, 0.2, 0.3])), base_step=0.01).prepare(ticks)
    assert choice.name == "interpreted"  # 50 ticks do not pay for a compile
    per_tick = COSTS.python_node_tick * COSTS.members_interpreted - COSTS.compiled_node_tick
    assert choice.estimate.saving_s == pytest.approx(per_tick * nodes * ticks * 3, rel=1e-6)


def test_a_run_of_unknown_length_is_not_weighed(cache):
    sim = Simulator(leaky_loop(), base_step=0.01)
    assert sim.prepare(None).estimate is None and sim.engine.name == "python"


def test_a_diagram_that_cannot_compile_is_weighed_without_looking_at_the_cache(cache, monkeypatch):
    looked = []
    monkeypatch.setattr(
        "blocks.engine.trace.numba_source.is_cached", lambda trace: looked.append(trace)
    )
    monkeypatch.setattr(
        "blocks.engine.trace.numba_source.numba_available", lambda: "numba is not installed"
    )
    choice = Simulator(leaky_loop(), base_step=0.01).prepare(10**9)
    assert choice.name == "python" and choice.note == "not compiled: numba is not installed"
    assert choice.estimate.cached is False and not looked


def test_the_cost_model_is_one_table():
    assert dataclasses.is_dataclass(COSTS)
    values = dataclasses.asdict(COSTS)
    assert all(isinstance(v, float) and v > 0 for v in values.values()), values
    assert COSTS.compiled_node_tick < COSTS.python_node_tick
