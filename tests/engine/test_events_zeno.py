"""Events fire once, and a Zeno run stops: the bouncing ball against its closed form.

A ball dropped from h0 = 1 m (h' = v, v' = -g, at h = 0 v -> -e v) hits the
floor at t_1 = sqrt(2 h0 / g) with speed v_1 = sqrt(2 g h0), then at
t_(n+1) = t_n + 2 v_1 e^n / g, a geometric series that converges to the Zeno
time t* = t_1 + 2 v_1 e / (g (1 - e)): infinitely many bounces before t*, and no
solution past it. Every run's bounces are checked against these times, and a run
past t* must fail there, naming the ball, on every engine.
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

from blocks import Diagram, Members, Simulator
from blocks.engine.continuous import SolverOptions
from blocks.errors import SimulationError
from blocks.library import Constant
from tests.engine.continuous_blocks import BouncingBall, Decay, Thermostat

G, H0, BASE = 9.81, 1.0, 0.01
TIGHT = SolverOptions(method="dopri5", rtol=1e-10, atol=1e-12)
#: How far below the floor the ball may be seen: its travel in a located event's bracket
#: (1e-12 max(1, t) s at under 5 m/s), with a wide margin; an unresolved bounce is metres.
FLOOR = 1e-9


def bounce_times(e: float, before: float) -> np.ndarray:
    """The closed-form impact times t_n < ``before`` of the ball dropped from H0."""
    t, speed = math.sqrt(2 * H0 / G), math.sqrt(2 * G * H0)
    times = []
    while t < before:
        times.append(t)
        speed *= e
        t += 2 * speed / G
    return np.array(times)


def zeno_time(e: float) -> float:
    """The time the bounces converge to: t_1 + 2 v_1 e / (g (1 - e))."""
    return math.sqrt(2 * H0 / G) + 2 * math.sqrt(2 * G * H0) * e / (G * (1 - e))


def ball_diagram(e: float = 0.8, test_direction: bool = True) -> Diagram:
    d = Diagram("ball")
    d.add("ball", BouncingBall(h0=H0, e=e, g=G, test_direction=test_direction))
    d.record("ball.h", "ball.v")
    return d


def run(diagram, duration, engine="interpreted", solver=TIGHT, base_step=BASE):
    sim = Simulator(diagram, base_step=base_step, engine=engine, solver=solver)
    return sim.run(duration)


def events_of(results) -> list[dict]:
    return results.metadata["solver"]["events"]


def last_integrated(results) -> float:
    """The end of the run's last interval: its continuous states go one tick past the last row."""
    return results.t[-1] + BASE


@pytest.mark.parametrize("engine", ["interpreted", "python"])
@pytest.mark.parametrize("test_direction", [True, False])
def test_six_bounces_are_six_events(engine, test_direction):
    # The finding: 12 events for 6 bounces, the crossing seen again 6e-13 s after each
    # bounce on the way up; a block not testing the direction then fell through the floor.
    results = run(ball_diagram(test_direction=test_direction), 2.95, engine)
    exact = bounce_times(0.8, last_integrated(results))
    events = events_of(results)
    assert len(exact) == 6 and len(events) == 6
    assert all(e["surface"] == "ball[0]" and e["direction"] == -1 for e in events)
    assert np.max(np.abs(np.array([e["t"] for e in events]) - exact)) < 1e-9
    assert results["ball.h"].min() > -FLOOR


def test_the_floor_stays_masked_across_a_tick():
    """A bounce 1e-13 s before a tick: the next interval starts with the floor still masked."""
    # Dropped from h0 so that the first impact, sqrt(2 h0 / g), falls just before t = 0.5;
    # the ball is still below the floor at the tick, rising.
    first = 0.5 - 1e-13
    d = Diagram("ball")
    d.add("ball", BouncingBall(h0=G * first**2 / 2, e=0.8, g=G, test_direction=False))
    d.record("ball.h", "ball.v")
    results = Simulator(d, base_step=0.5, solver=TIGHT).run(1.0)
    times = [e["t"] for e in events_of(results)]
    assert len(times) == 2  # at t1 and t1 + 2 (0.8 g t1) / g, both before the run's 1.5 s
    assert abs(times[0] - first) < 1e-12 and abs(times[1] - 2.6 * first) < 1e-9
    assert results["ball.v"][-1, 0] == pytest.approx(0.8 * G * first - G * (1.0 - first))


@pytest.mark.parametrize("e", [0.3, 0.8, 0.95])
@pytest.mark.parametrize("method", ["dopri5", "dop853"])
@pytest.mark.parametrize("test_direction", [True, False])
def test_every_bounce_before_the_zeno_time_is_one_event(e, method, test_direction):
    # The run ends a tick and a little before t*: some 30 (e = 0.3: 4) bounces, the last
    # ones milliseconds apart.
    zeno = zeno_time(e)
    duration = math.floor(zeno / BASE) * BASE - BASE
    solver = SolverOptions(method, rtol=1e-10, atol=1e-12)
    results = run(ball_diagram(e, test_direction), duration, solver=solver)
    assert results.status == "completed"
    exact = bounce_times(e, last_integrated(results))
    times = np.array([ev["t"] for ev in events_of(results)])
    assert len(times) == len(exact)
    assert np.max(np.abs(times - exact)) < 1e-7  # 1e-12 s per location, over some 100 bounces
    assert results["ball.h"].min() > -FLOOR


#: How close each method comes to the Zeno time: bdf restarts at order 1 after every
#: bounce, and its bounce times drift from the closed form by 2e-5 s on the way.
ZENO_REACHED = {"dopri5": 1e-6, "dop853": 1e-6, "radau": 1e-6, "bdf": 1e-4}
#: bdf's ball loses energy at each bounce (order 1 after each restart); where the bounces
#: shrink fast (e = 0.5) it steps over one near the Zeno time (docs/engine.md, Limits).
EVERY_E = [0.1, 0.5, 0.8, 0.95]
ZENO_CASES = [(m, e) for m in ("dopri5", "dop853", "radau") for e in EVERY_E] + [("bdf", 0.8)]


@pytest.mark.parametrize(("method", "e"), ZENO_CASES)
def test_past_the_zeno_time_the_run_fails_naming_the_ball_and_the_time(method, e):
    zeno = zeno_time(e)
    solver = SolverOptions(method, rtol=1e-10, atol=1e-12)
    with pytest.raises(SimulationError) as info:
        run(ball_diagram(e, test_direction=False), zeno + 0.5, solver=solver)
    err = info.value
    assert err.block == "ball"
    assert abs(err.time - zeno) < ZENO_REACHED[method]
    assert f"t = {err.time:.9g} s" in str(err) and "'ball'" in str(err) and "Zeno" in str(err)
    limit = float(str(err).split("converge to t = ")[1].split(" s")[0])
    assert abs(limit - zeno) < ZENO_REACHED[method]  # the series' sum, from the last gaps
    results = err.results
    assert results.status == "failed" and results.t[-1] < zeno
    assert results["ball.h"].min() > -FLOOR  # never through the floor on the way there
    assert all(ev["direction"] == -1 for ev in events_of(results))


def test_a_members_run_names_the_member_whose_events_accumulate():
    d = ball_diagram()
    d.add("u", Constant(Members([1.0, 2.0])))
    d.add("lag", Decay(a=1.0, x0=0.0, with_input=True))
    d.connect("u.y", "lag.u")
    with pytest.raises(SimulationError, match=r"'ball' \(surface ball\[0\]\) in member 0") as info:
        run(d, 4.5)
    assert info.value.block == "ball" and abs(info.value.time - zeno_time(0.8)) < 1e-6


def test_rk4_stops_where_its_step_no_longer_resolves_the_bounces():
    """A fixed step sees no flight shorter than itself: a gap below the step counts as short."""
    step, e = 0.001, 0.8
    zeno = zeno_time(e)
    solver = SolverOptions("rk4", step=step)
    before = run(ball_diagram(e), 4.0, solver=solver)
    exact = bounce_times(e, last_integrated(before))
    times = np.array([ev["t"] for ev in events_of(before)])
    assert len(times) == len(exact) and np.max(np.abs(times - exact)) < 1e-7
    with pytest.raises(SimulationError) as info:
        run(ball_diagram(e), 4.5, solver=solver)
    err = info.value
    assert err.block == "ball" and zeno - step / (1 - e) < err.time < zeno
    assert err.results["ball.h"].min() > -FLOOR


def test_a_switch_chattering_at_a_steady_period_stops_the_run():
    # Hysteresis of 1e-10 K on a rate of about 1 K/s: a switch every 1e-10 s from the time
    # T first reaches 21 K, t = 10 ln(10/9) (T = 30 - 10 exp(-t/10)).
    d = Diagram("thermostat")
    d.add("h", Thermostat(lo=21.0 - 1e-10, hi=21.0))
    d.record("h.T")
    with pytest.raises(SimulationError, match=r"block 'h' \(surface h\[\d\]\) chatter") as info:
        run(d, 3.0, base_step=0.1)
    assert info.value.block == "h"
    assert abs(info.value.time - 10 * math.log(10 / 9)) < 1e-8
    assert info.value.results.status == "failed"


@pytest.mark.parametrize("engine", ["interpreted", "python"])
def test_a_thermostat_switches_once_per_crossing(engine):
    # With 2 K of hysteresis every switch is a crossing of its own surface, none seen twice.
    d = Diagram("thermostat")
    d.add("h", Thermostat())
    d.record("h.T", "h.on")
    results = run(d, 60.0, engine, base_step=0.1)
    events = events_of(results)
    assert len(events) >= 4
    pairs = [(e["surface"], e["direction"]) for e in events]
    assert pairs[0] == ("h[0]", 1)  # off at 21: T rises through hi
    assert all(p in (("h[0]", 1), ("h[1]", -1)) for p in pairs)  # off at hi, on at lo only
    assert all(a != b for a, b in pairwise(pairs))  # alternating
    gaps = np.diff([e["t"] for e in events])
    assert np.all(gaps > 1.0)


def test_the_engines_agree_on_the_bounces_and_on_the_zeno_failure():
    """Interpreted, generated Python and numba-compiled: the same events and the same stop."""
    pytest.importorskip("numba")
    zeno = zeno_time(0.8)
    outcomes = {}
    for engine in ("interpreted", "python", "compiled"):
        before = run(ball_diagram(test_direction=False), 4.04, engine)
        with pytest.raises(SimulationError) as info:
            run(ball_diagram(test_direction=False), 4.5, engine)
        outcomes[engine] = (before, info.value)
    reference, _ = outcomes["interpreted"]
    times = np.array([e["t"] for e in events_of(reference)])
    assert len(times) == len(bounce_times(0.8, last_integrated(reference)))
    for engine, (before, err) in outcomes.items():
        assert np.array_equal([e["t"] for e in events_of(before)], times), engine
        assert before["ball.h"].min() > -FLOOR, engine
        assert err.block == "ball" and abs(err.time - zeno) < 1e-6, engine
        assert err.time == outcomes["interpreted"][1].time, engine
        assert err.results.status == "failed", engine
