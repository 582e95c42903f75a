"""Continuous blocks in the engine: the solver between ticks, events, hybrid semantics, faults.

Each against independent math: closed forms (exponential decay, ∫ sin, the
bounce times of a ball), python-control's exact zero-order-hold discretization
for the hybrid case, and the same run on every engine.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.engine.continuous import SolverOptions
from blocks.errors import SampleTimeError, SimulationError
from blocks.library import LTI, Constant, Gain, Sine, Sum
from tests.engine.continuous_blocks import (
    BouncingBall,
    Decay,
    Integrate,
    NaNAfter,
    StateSpace2,
    Stiff,
    Thermostat,
)

TIGHT = SolverOptions(method="dopri5", rtol=1e-10, atol=1e-12)


def run(diagram, duration, engine="interpreted", base_step=0.01, solver=TIGHT):
    sim = Simulator(diagram, base_step=base_step, engine=engine, solver=solver)
    return sim.run(duration), sim


def decay_diagram(a=2.0):
    d = Diagram("decay")
    d.add("p", Decay(a=a, x0=1.0))
    d.record("p.y")
    return d


@pytest.mark.parametrize("engine", ["interpreted", "python"])
@pytest.mark.parametrize("method", ["dopri5", "dop853"])
def test_decay_matches_the_exponential(engine, method):
    results, _ = run(decay_diagram(), 2.0, engine, solver=SolverOptions(method, 1e-10, 1e-12))
    exact = np.exp(-2.0 * results.t)
    assert np.max(np.abs(results["p.y"][:, 0] - exact)) < 1e-9
    assert results.metadata["solver"]["steps"] > 0


def test_rk4_is_fourth_order():
    errors = []
    for step in (0.02, 0.01):
        opts = SolverOptions("rk4", step=step)
        results, _ = run(decay_diagram(), 2.0, solver=opts, base_step=0.02)
        errors.append(abs(results["p.y"][-1, 0] - math.exp(-4.0)))
    assert 14 < errors[0] / errors[1] < 18


@pytest.mark.parametrize("engine", ["interpreted", "python"])
def test_sources_are_evaluated_at_minor_steps(engine):
    # ∫ sin(ω t) dt = (1 − cos ω t)/ω: a source held between ticks would be off by O(dt).
    d = Diagram("int_sine")
    d.add("s", Sine(amplitude=1.0, frequency=1.0))
    d.add("i", Integrate())
    d.connect("s.y", "i.u")
    d.record("i.y")
    results, _ = run(d, 3.0, engine, base_step=0.1)
    w = 2 * math.pi
    exact = (1 - np.cos(w * results.t)) / w
    assert np.max(np.abs(results["i.y"][:, 0] - exact)) < 1e-9


def bounce_times(h0=1.0, e=0.8, g=9.81, n=6):
    t = math.sqrt(2 * h0 / g)
    times, v = [t], math.sqrt(2 * g * h0)
    for _ in range(n - 1):
        v *= e
        t += 2 * v / g
        times.append(t)
    return np.array(times)


@pytest.mark.parametrize("engine", ["interpreted", "python"])
@pytest.mark.parametrize("method", ["dopri5", "dop853", "rk4"])
def test_bounces_are_located_to_a_nanosecond(engine, method):
    d = Diagram("ball")
    d.add("ball", BouncingBall())
    d.record("ball.h")
    opts = SolverOptions(method, 1e-10, 1e-12, step=0.001)
    results, _ = run(d, 3.2, engine, base_step=0.01, solver=opts)
    events = results.metadata["solver"]["events"]
    times = np.array([e["t"] for e in events])
    exact = bounce_times(n=len(times))
    assert len(times) >= 5
    assert np.max(np.abs(times - exact)) < 1e-9
    assert all(e["surface"] == "ball[0]" and e["direction"] == -1 for e in events)  # none twice
    assert np.all(results["ball.h"][:, 0] > -1e-9)  # never below the floor at a tick


@pytest.mark.parametrize("engine", ["interpreted", "python"])
def test_a_mode_switches_exactly_at_its_surface(engine):
    # T rises from 20 with the heater on: T(t) = 30 − 10 e^(−t/10), at 21 when t = 10 ln(10/9).
    d = Diagram("thermostat")
    d.add("h", Thermostat())
    d.record("h.T", "h.on")
    results, _ = run(d, 5.0, engine, base_step=0.1)
    first = results.metadata["solver"]["events"][0]
    assert first["surface"] == "h[0]" and first["direction"] == 1
    assert abs(first["t"] - 10 * math.log(10 / 9)) < 1e-9
    assert results["h.on"][-1, 0] == 0.0


@pytest.mark.parametrize("engine", ["interpreted", "python"])
def test_a_discrete_controller_on_a_continuous_plant_equals_the_sampled_diagram(engine):
    # A PI-like discrete loop around a second-order plant; the same loop with the plant
    # discretized exactly (zero-order hold, python-control) must give the same samples.
    dt = 0.05

    def loop(plant):
        d = Diagram("hybrid")
        d.add("r", Constant(1.0))
        d.add("e", Sum("+-"))
        d.add("k", LTI(control.tf([0.8, 0.5], [1, -1], dt), dt=dt))  # discrete PI
        d.add("plant", plant)
        d.connect("r.y", "e.u1")
        d.connect("plant.y", "e.u2")
        d.connect("e.y", "k.u")
        d.connect("k.y", "plant.u")
        d.record("plant.y")
        return d

    w, z = 2.0, 0.3
    continuous = control.ss([[0, 1], [-w * w, -2 * z * w]], [[0], [1]], [[1, 0]], [[0]])
    sampled = LTI(continuous, dt=dt, method="zoh")
    hybrid, _ = run(loop(StateSpace2(w, z)), 5.0, engine, base_step=dt / 5)
    reference, _ = run(loop(sampled), 5.0, "interpreted", base_step=dt / 5)
    on_samples = np.isclose(np.mod(hybrid.t + 1e-12, dt), 0.0, atol=1e-9)
    diff = hybrid["plant.y"][on_samples, 0] - reference["plant.y"][on_samples, 0]
    assert np.max(np.abs(diff)) < 1e-8


def everything_diagram(members: bool = True):
    """Events, a mode, minor-step sources and a discrete loop in one diagram: one compile."""
    from blocks import Members

    d = Diagram("everything")
    d.add("ball", BouncingBall())
    d.add("heater", Thermostat())
    d.add("s", Sine(amplitude=2.0, frequency=0.7))
    d.add("g", Gain(3.0))
    d.add("lag", Decay(a=1.5, x0=0.0, with_input=True))
    d.connect("s.y", "g.u")
    d.connect("g.y", "lag.u")
    d.add("r", Constant(Members([1.0, 2.0]) if members else 1.0))
    d.add("e", Sum("+-"))
    d.add("k", LTI(control.tf([0.8, 0.5], [1, -1], 0.05), dt=0.05))
    d.add("plant", StateSpace2())
    d.connect("r.y", "e.u1")
    d.connect("plant.y", "e.u2")
    d.connect("e.y", "k.u")
    d.connect("k.y", "plant.u")
    d.record("ball.h", "heater.T", "lag.y", "plant.y")
    return d


def test_the_compiled_engine_integrates_as_the_interpreted_one():
    d = everything_diagram()
    compiled, sim = run(d, 3.2, "compiled")
    assert sim.engine.name == "compiled"
    interpreted, _ = run(d, 3.2, "interpreted")
    for name in ("ball.h", "heater.T", "lag.y", "plant.y"):
        assert np.max(np.abs(compiled[name] - interpreted[name])) < 1e-10, name
    solver = compiled.metadata["solver"]
    for member in (0, 1):  # each member has the ball, integrated with its own steps
        ball = [e for e in solver["events"] if e["surface"] == "ball[0]" and e["member"] == member]
        times = np.array([e["t"] for e in ball])
        assert all(e["direction"] == -1 for e in ball)  # every event a bounce, none seen twice
        assert len(times) >= 6 and np.max(np.abs(times - bounce_times(n=len(times)))) < 1e-9
    assert solver["steps"] > 0 and solver["rhs_evaluations"] > 6 * solver["steps"] // 2
    assert {e["member"] for e in solver["events"]} == {0, 1}


def test_python_and_interpreted_engines_agree_to_round_off():
    d = everything_diagram(members=False)
    python, sim = run(d, 1.0, "python")
    assert sim.engine.name == "python"
    interpreted, _ = run(d, 1.0, "interpreted")
    for name in ("ball.h", "heater.T", "lag.y", "plant.y"):
        assert np.max(np.abs(python[name] - interpreted[name])) < 1e-13, name


def test_a_continuous_block_has_no_sample_time():
    from blocks import Block

    class Wrong(Block):
        def __init__(self):
            super().__init__(outputs={"y": 1}, continuous_states=1, sample_time=0.01)

    with pytest.raises(SampleTimeError, match="continuous block runs at every tick"):
        Wrong()


@pytest.mark.parametrize("engine", ["interpreted"])
def test_a_state_that_runs_away_stops_the_run_naming_block_and_time(engine):
    d = Diagram("runaway")
    d.add("p", NaNAfter(t1=0.5))
    d.record("p.y")
    with pytest.raises(SimulationError) as info:
        run(d, 2.0, engine, solver=SolverOptions(rtol=1e-8, atol=1e-10, max_steps=20_000))
    err = info.value
    assert err.block == "p"
    assert 0.7 < err.time < 0.8  # π/4 = 0.785
    assert err.results is not None and len(err.results.t) > 0  # what it computed is kept


def test_a_stiff_problem_is_refused_and_radau_runs_it():
    d = Diagram("vdp")
    d.add("p", Stiff())
    d.record("p.y")
    with pytest.raises(SimulationError, match="stiff.*radau or bdf"):
        run(d, 1.0, solver=SolverOptions(rtol=1e-6, atol=1e-8))
    results, _ = run(d, 1.0, solver=SolverOptions("radau", rtol=1e-6, atol=1e-8), base_step=0.1)
    assert results.status == "completed"
    assert 1.0 < results["p.y"][-1, 0] < 2.0  # the slow branch: x decreases slowly from 2


def test_a_block_failing_between_ticks_is_named():
    class Broken(Decay):
        def derivatives(self, t, state, inputs):
            if t > 0.25:
                raise ValueError("no derivative here")
            return super().derivatives(t, state, inputs)

    d = Diagram("broken")
    d.add("b", Broken())
    d.record("b.y")
    with pytest.raises(SimulationError, match=r"block 'b' failed in derivatives\(\)"):
        run(d, 1.0, "interpreted", base_step=0.1)


@pytest.mark.parametrize("engine", ["interpreted"])
def test_members_of_a_continuous_run_each_follow_their_closed_form(engine):
    from blocks import Members

    d = Diagram("members")
    d.add("s", Constant(Members([1.0, 2.0, 3.0])))
    d.add("p", Decay(a=1.0, x0=0.0, with_input=True))
    d.connect("s.y", "p.u")
    d.record("p.y")
    together, _ = run(d, 2.0, engine)
    for i, u in enumerate([1.0, 2.0, 3.0]):
        exact = u * (1 - np.exp(-together.t))
        assert np.max(np.abs(together["p.y"][i, :, 0] - exact)) < 1e-9


def test_a_continuous_diagram_needs_a_base_step():
    with pytest.raises(SampleTimeError, match="give the base step"):
        Simulator(decay_diagram())
