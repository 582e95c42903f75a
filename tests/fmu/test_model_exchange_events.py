"""Model exchange with events: a hand-written bouncing ball with a kick at t = 0.1234 s.

Between events the ball's motion is a parabola, which RK4 integrates exactly.
The kick is a time event: the block shortens a substep to end on it, so up to
the first bounce the run equals the closed form to rounding. The bounce is a
state event, handled at the end of the substep in which h changed sign (not
located within it): it is seen within one substep of the true bounce time.
"""

from __future__ import annotations

import math

from blocks.engine import Diagram, Simulator
from fmu.block import FMUBlock

G, T_KICK, KICK, DT, SUBSTEPS = 9.81, 0.1234, 1.0, 0.01, 4


def exact_height(t: float) -> float:
    """h(t) before the first bounce: free fall from 1 m, v += KICK at T_KICK."""
    if t < T_KICK:
        return 1.0 - G * t * t / 2
    h1, v1, s = 1.0 - G * T_KICK**2 / 2, -G * T_KICK + KICK, t - T_KICK
    return h1 + v1 * s - G * s * s / 2


def first_bounce() -> float:
    h1, v1 = 1.0 - G * T_KICK**2 / 2, -G * T_KICK + KICK
    return T_KICK + (v1 + math.sqrt(v1 * v1 + 2 * G * h1)) / G


def run_ball(path, duration=1.5):
    d = Diagram()
    d.add("ball", FMUBlock(str(path), dt=DT, substeps=SUBSTEPS))
    d.record("ball.h", "ball.v", "ball.bounces")
    return Simulator(d).run(duration)


def test_the_time_event_is_hit_exactly(ball_fmu):
    results = run_ball(ball_fmu)
    before = [
        abs(h - exact_height(t))
        for t, h in zip(results.t, results["ball.h"][:, 0], strict=True)
        if t < first_bounce()
    ]
    assert len(before) > 50
    assert max(before) < 1e-12


def test_the_state_event_is_seen_within_one_substep(ball_fmu):
    results = run_ball(ball_fmu)
    bounces = results["ball.bounces"][:, 0]
    k = next(i for i, b in enumerate(bounces) if b >= 1)
    assert first_bounce() <= results.t[k] < first_bounce() + DT + 1e-12
    assert bounces[-1] >= 2
    assert results["ball.h"][:, 0].min() >= -DT / SUBSTEPS * 5  # never deep below the floor
    after = results["ball.v"][k, 0]
    assert after > 0  # bouncing up, slower: restitution 0.8


def test_a_terminate_request_from_the_event_update_ends_the_run(ball_fmu):
    d = Diagram()
    d.add(
        "ball", FMUBlock(str(ball_fmu), dt=DT, substeps=SUBSTEPS, start_values={"max_bounces": 2})
    )
    d.record("ball.bounces")
    results = Simulator(d, fused=False).run(10.0)
    assert results.status == "stopped"
    assert results.metadata["stopped_by"] == "ball"
    assert "terminateSimulation" in results.metadata["stop_reason"]
    assert results["ball.bounces"][-1, 0] == 1.0  # the second bounce ended the step
    assert first_bounce() < results.metadata["stop_time"] < 10.0
