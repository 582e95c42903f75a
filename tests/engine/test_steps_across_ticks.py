"""The solver's steps end only where the diagram needs them; rows between are its dense output.

Each against independent math: closed forms (a harmonic oscillator, the integral
of a step and of a pulse train, an integrator reset at ticks), the same run on a
coarser grid (a grid that ends no step cannot change the steps, so the rows at
the times both grids share are the same bits), scipy's own single call for
radau and bdf, and the compiled engine against the generated Python one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blocks import Block, Diagram, Simulator
from blocks.engine import ops
from blocks.engine.backend import SCALAR
from blocks.engine.continuous import SolverOptions, continuous_part
from blocks.engine.continuous.carry import next_end_tick
from blocks.engine.inport import Inport
from blocks.engine.schedule import compile_plan
from blocks.errors import DiagramError
from blocks.library import Constant, Gain, Pulse, Step, ZeroOrderHold
from blocks.library.integrator import DiscreteIntegrator
from tests.engine.continuous_blocks import BouncingBall, Decay, Integrate, StateSpace2, Stiff


class Oscillator(Block):
    """x'' = -w² x from x = 1, v = 0: x = cos(w t)."""

    def __init__(self, w: float = 2.0) -> None:
        self.w = w
        super().__init__(outputs={"x": 1}, feedthrough=False, continuous_states=2)

    def initial_state(self) -> tuple:
        return (1.0, 0.0)

    def output(self, t, state, inputs):
        return ((state[0],),)

    def derivatives(self, t, state, inputs):
        return (state[1], -self.w * self.w * state[0])


def oscillator(w: float = 2.0) -> Diagram:
    d = Diagram("oscillator")
    d.add("p", Oscillator(w))
    d.record("p.x")
    return d


def run(diagram, duration, base_step, solver, engine="python"):
    sim = Simulator(diagram, base_step=base_step, engine=engine, solver=solver)
    return sim.run(duration)


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
@pytest.mark.parametrize(("engine", "rtol"), [("interpreted", 1e-6), ("python", 1e-10)])
def test_rows_between_steps_are_the_dense_output_to_the_tolerance(method, engine, rtol):
    results = run(oscillator(), 10.0, 0.001, SolverOptions(method, rtol, rtol / 100), engine)
    solver = results.metadata["solver"]
    assert solver["steps"] < len(results.t) / 10  # far fewer steps than ticks
    error = np.abs(results["p.x"][:, 0] - np.cos(2.0 * results.t)).max()
    assert error < 5 * rtol  # the global error of the tolerance, over 3 periods (2-2.6 rtol)


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
def test_a_grid_that_ends_no_step_does_not_change_the_solution(method):
    opts = SolverOptions(method, 1e-8, 1e-10)
    d = Diagram("two lags")
    d.add("lag", Decay(a=3.0))
    d.add("p", Oscillator())
    d.record("lag.y", "p.x")
    fine = run(d, 2.5, 2.0**-10, opts)  # grids of binary fractions: shared times are equal
    coarse = run(d, 2.5, 2.0**-7, opts)
    shared, at = np.isin(fine.t, coarse.t), np.isin(coarse.t, fine.t)
    assert shared.sum() > 100
    for signal in ("lag.y", "p.x"):  # no surface: the same steps, the same bits
        assert np.array_equal(fine[signal][shared], coarse[signal][at]), signal


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
def test_a_grid_moves_a_crossing_within_its_location_tolerance_only(method):
    # The surfaces of a step longer than a tick are looked at every tick's length, so a
    # finer grid starts a crossing's bracket elsewhere: the same steps and events, their
    # times within the location tolerance (1e-12 s), the rows within what that moves.
    opts = SolverOptions(method, 1e-8, 1e-10)
    d = Diagram("ball and lag")
    d.add("ball", BouncingBall())
    d.add("lag", Decay(a=3.0))
    d.record("ball.h", "lag.y")
    fine = run(d, 2.5, 2.0**-10, opts)
    coarse = run(d, 2.5, 2.0**-7, opts)
    shared, at = np.isin(fine.t, coarse.t), np.isin(coarse.t, fine.t)
    for signal in ("ball.h", "lag.y"):
        np.testing.assert_allclose(fine[signal][shared], coarse[signal][at], rtol=0, atol=1e-10)
    a, b = fine.metadata["solver"], coarse.metadata["solver"]
    assert a["steps"] == b["steps"] and len(a["events"]) == len(b["events"]) == 4
    for x, y in zip(a["events"], b["events"], strict=True):
        assert (x["surface"], x["direction"]) == (y["surface"], y["direction"])
        assert abs(x["t"] - y["t"]) < 2e-12


class Turning(Block):
    """A held state whose surface turns: x' = 0, g = sin(pi t / T); each crossing is counted.

    Nothing limits the solver's step (x never changes), so it grows far past the ticks,
    while g goes through zero and back every 2 T.
    """

    def __init__(self, period: float = 0.25) -> None:
        self.period = period
        super().__init__(outputs={"n": 1}, feedthrough=False, continuous_states=1, zero_crossings=1)

    def initial_state(self) -> tuple:
        return (1.0, 0.0)  # x, then the count of crossings (a mode)

    def output(self, t, state, inputs):
        return ((state[1],),)

    def derivatives(self, t, state, inputs):
        return (0.0 * state[0],)

    def zero_crossings(self, t, state, inputs):
        return (ops.sin(math.pi * t / self.period),)

    def on_crossing(self, t, state, inputs, crossed):
        return (state[0], state[1] + ops.fabs(crossed[0]))


@pytest.mark.parametrize(
    ("method", "engine"),
    [("dopri5", "interpreted"), ("dop853", "python"), ("dopri5", "compiled"),
     ("radau", "interpreted"), ("bdf", "interpreted")],
)  # fmt: skip
def test_a_surface_that_turns_inside_a_long_step_is_seen(method, engine):
    if engine == "compiled":
        pytest.importorskip("numba")
    d = Diagram("turning")
    d.add("b", Turning(0.25))
    d.record("b.n")
    results = run(d, 2.1, 0.01, SolverOptions(method, 1e-6, 1e-9), engine)
    solver = results.metadata["solver"]
    # fewer steps than ticks, steps of many ticks among them (bdf restarts at order 1 at
    # each event: 115 steps, dopri5 15)
    assert solver["steps"] < len(results.t)
    times = [e["t"] for e in solver["events"]]
    np.testing.assert_allclose(times, 0.25 * np.arange(1, 9), rtol=0, atol=1e-9)
    assert results["b.n"][-1, 0] == 8.0


#: The sample time of the hybrid loop's controller (a binary fraction: 2^-4 s).
SAMPLE = 0.0625


def hybrid() -> Diagram:
    """A second-order plant under a sampled integral controller."""
    d = Diagram("hybrid")
    d.add("plant", StateSpace2())
    d.add("hold", ZeroOrderHold(dt=SAMPLE))
    d.add("k", Gain(-4.0))
    d.add("u", DiscreteIntegrator(K=1.0, dt=SAMPLE, initial=1.0))
    d.connect("plant.y", "hold.u")
    d.connect("hold.y", "k.u")
    d.connect("k.y", "u.u")
    d.connect("u.y", "plant.u")
    d.record("plant.y")
    return d


def test_a_step_ends_where_a_sampled_block_feeding_the_part_hits_and_nowhere_else():
    opts = SolverOptions("dopri5", 1e-8, 1e-10)
    fine = run(hybrid(), 2.0, SAMPLE / 8, opts)
    coarse = run(hybrid(), 2.0, SAMPLE, opts)  # every tick ends a step there
    at = np.isin(fine.t, coarse.t)
    assert at.sum() == len(coarse.t)
    assert np.array_equal(fine["plant.y"][at], coarse["plant.y"])
    assert fine.metadata["solver"]["steps"] <= coarse.metadata["solver"]["steps"]


def test_the_ends_table_comes_from_the_schedule():
    d = hybrid()
    d.add("monitor", ZeroOrderHold(dt=SAMPLE / 4))  # samples the plant, feeds nothing back
    d.connect("plant.y", "monitor.u")
    plan = compile_plan(d, SCALAR, SAMPLE / 8)
    part = continuous_part(plan)
    table = part.ends.table()
    ends = [k for k in range(32) if next_end_tick(k, table, 0, plan.hyperperiod) == k]
    assert ends == [0, 8, 16, 24]  # where the controller's integrator hits, not the monitor
    assert next_end_tick(9, table, 0, plan.hyperperiod) == 16


def test_a_step_switches_exactly_at_its_time():
    # x' = step(t): x = (t - ts) for t >= ts, whatever the grid and the tolerances.
    ts = 0.123456789
    d = Diagram("step")
    d.add("s", Step(step_time=ts, initial=0.0, final=1.0))
    d.add("x", Integrate())
    d.connect("s.y", "x.u")
    d.record("x.y", "s.y")
    results = run(d, 1.0, 0.01, SolverOptions("dopri5", 1e-3, 1e-3))
    exact = np.maximum(results.t - ts, 0.0)
    assert np.abs(results["x.y"][:, 0] - exact).max() < 1e-14
    assert results.metadata["solver"]["steps"] < 30


def test_a_pulse_switches_exactly_at_its_edges():
    # x' = pulse: the time spent high so far, a piecewise linear closed form.
    period, duty, delay = 0.0937, 0.3, 0.0411
    d = Diagram("pulse")
    d.add("p", Pulse(amplitude=2.0, period=period, duty=duty, delay=delay))
    d.add("x", Integrate())
    d.connect("p.y", "x.u")
    d.record("x.y")
    results = run(d, 1.0, 0.01, SolverOptions("dop853", 1e-4, 1e-4))
    cycles = np.maximum(results.t - delay, 0.0) / period
    high = (np.floor(cycles) * duty + np.minimum(cycles - np.floor(cycles), duty)) * period
    assert np.abs(results["x.y"][:, 0] - 2.0 * high).max() < 1e-13


def test_a_reset_at_a_tick_restarts_the_step():
    # The continuous integrator is reset at every tick where the pulse is high: its state
    # changes at those ticks, so the solver starts afresh from it there.
    d = Diagram("reset")
    d.add("one", Constant(1.0))
    d.add("p", Pulse(amplitude=1.0, period=0.25, duty=0.2, delay=0.1))
    d.add("x", DiscreteIntegrator(method="continuous", reset=True))
    d.connect("one.y", "x.u")
    d.connect("p.y", "x.reset")
    d.record("x.y", "p.y")
    results = run(d, 1.0, 0.01, SolverOptions("dopri5", 1e-6, 1e-9))
    t, high = results.t, results["p.y"][:, 0] > 0.5
    last = np.where(high, t, -np.inf)
    last = np.maximum.accumulate(np.concatenate([[0.0], last[:-1]]))  # last reset before
    assert np.abs(results["x.y"][:, 0] - (t - last)).max() < 1e-12


def test_a_source_with_time_events_may_not_have_inputs():
    class Switched(Step):
        def __init__(self) -> None:
            Block.__init__(self, inputs={"u": 1}, outputs={"y": 1})
            self.step_time, self._before, self._after = 0.5, (0.0,), (1.0,)

    d = Diagram("bad")
    d.add("c", Constant(0.0))
    d.add("s", Switched())
    d.add("x", Integrate())
    d.connect("c.y", "s.u")
    d.connect("s.y", "x.u")
    d.record("x.y")
    with pytest.raises(DiagramError, match=r"'s' declares time events \(has_time_events\) but"):
        Simulator(d, base_step=0.01)


@pytest.mark.parametrize("engine", ["interpreted", "python", "compiled"])
def test_an_input_set_from_outside_between_ticks_ends_every_step(engine):
    # x' = u with u set by the caller before each tick (an Inport: an exported part's
    # input): each tick may change what the part reads, so each ends a step, and x is
    # the staircase's integral, exactly.
    if engine == "compiled":
        pytest.importorskip("numba")
    d = Diagram("driven")
    u = Inport(1, 0.0)
    d.add("u", u)
    d.add("x", Integrate())
    d.connect("u.y", "x.u")
    d.record("x.y")
    sim = Simulator(d, base_step=0.1, engine=engine, solver=SolverOptions("dopri5", 1e-8, 1e-10))
    state = sim.initial_state()
    slot = sim.plan.slots["u"].outputs[0]
    found = []
    for k in range(10):
        u.value = state.values[slot] = (float(k * k % 7),)
        sim.step(state)
        found.append(state.states[sim.plan.slots["x"].index][0])
    exact = np.cumsum([k * k % 7 for k in range(10)]) * 0.1
    np.testing.assert_allclose(found, exact, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize(("method", "name"), [("radau", "Radau"), ("bdf", "BDF")])
def test_radau_and_bdf_keep_their_solver_across_ticks(method, name):
    # Van der Pol at mu = 1000 over 1 s ticks: one scipy solver steps across all of them,
    # so the rows are its dense output and the work is that of a single call.
    mu, duration, rtol, atol = 1000.0, 1000.0, 1e-6, 1e-8  # one relaxation at about 800 s
    d = Diagram("vdp")
    d.add("p", Stiff(mu))
    d.record("p.y")
    results = run(d, duration, 1.0, SolverOptions(method, rtol, atol), "interpreted")
    calls = [0]

    def f(t, y):
        calls[0] += 1
        return [y[1], mu * (1.0 - y[0] * y[0]) * y[1] - y[0]]

    one = solve_ivp(f, (0.0, duration + 1.0), [2.0, 0.0], method=name, rtol=rtol, atol=atol,
                    dense_output=True)  # fmt: skip
    solver = results.metadata["solver"]
    assert abs(solver["steps"] - (one.t.size - 1)) <= 2  # the same steps, but near the end
    assert solver["rhs_evaluations"] <= 1.02 * calls[0]
    grid = results.t[results.t <= one.t[-2]]  # before scipy cuts its last step at its end
    rows = results["p.y"][: grid.size, 0]
    np.testing.assert_allclose(rows, one.sol(grid)[0], rtol=1e-12, atol=1e-12)


def everything() -> Diagram:
    """Time events, a reset at ticks, a bounce, a sampled loop: one diagram, one compile."""
    d = hybrid()
    d.add("s", Step(step_time=0.3333, initial=0.0, final=2.0))
    d.add("lag", Decay(a=2.0, x0=0.0, with_input=True))
    d.connect("s.y", "lag.u")
    d.add("one", Constant(1.0))
    d.add("p", Pulse(amplitude=1.0, period=0.37, duty=0.25, delay=0.05))
    d.add("x", DiscreteIntegrator(method="continuous", reset=True))
    d.connect("one.y", "x.u")
    d.connect("p.y", "x.reset")
    d.add("ball", BouncingBall())
    d.record("lag.y", "x.y", "ball.h")
    return d


def test_the_compiled_engine_steps_as_the_generated_python_one():
    pytest.importorskip("numba")
    opts = SolverOptions("dopri5", 1e-8, 1e-10)
    compiled = run(everything(), 2.0, SAMPLE / 8, opts, "compiled")
    python = run(everything(), 2.0, SAMPLE / 8, opts, "python")
    for signal in ("plant.y", "lag.y", "x.y", "ball.h"):
        assert np.array_equal(compiled[signal], python[signal]), signal
    a, b = compiled.metadata["solver"], python.metadata["solver"]
    assert a["events"] == b["events"] and a["steps"] == b["steps"]
    assert a["rhs_evaluations"] == b["rhs_evaluations"]
    exact = 1.0 - math.exp(-2.0 * (2.0 - 0.3333))  # x' = -2 x + 2 from the step on
    assert math.isclose(python["lag.y"][-1, 0], exact, rel_tol=1e-6)
