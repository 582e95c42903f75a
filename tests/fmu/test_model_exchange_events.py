"""Model exchange with events: a hand-written bouncing ball with a kick at t = 0.1234 s.

The ball (tests/fmu/ball/ball.c) falls from h = 1 m under g = 9.81 m/s²; the
kick v += 1 m/s at t = 0.1234 s is a time event, and each bounce (h crosses 0
downwards: v := -e v with e = 0.8, h := 0) a state event on the FMU's event
indicator h. Between events the motion is a parabola, which every method
integrates exactly (to rounding) and whose dense output (DOPRI5's quartic,
DOP853's 7th-order, RK4's cubic Hermite) is exact too: the located bounce
times must equal the analytic ones to the solver's root tolerance (1e-12 s per
bounce, slowly accumulating), far below the 1e-9 s asserted. Before the block
located events within the step (fixed RK4, events at substep ends) the first
bounce came 0.7 ms late with 4 substeps of 10 ms steps, the sixth 24 ms late.
"""

from __future__ import annotations

import math

import pytest

from blocks.engine import Diagram, Simulator
from blocks.errors import BlockFailure, ParameterError
from fmu.block import FMUBlock
from fmu.errors import FMUSolverError

G, E, T_KICK, KICK, DT, SUBSTEPS = 9.81, 0.8, 0.1234, 1.0, 0.01, 4
#: Bounces compared with the analytic times (the 8th is at t = 3.29 s).
BOUNCES = 8
TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def exact_height(t: float) -> float:
    """h(t) before the first bounce: free fall from 1 m, v += KICK at T_KICK."""
    if t < T_KICK:
        return 1.0 - G * t * t / 2
    h1, v1, s = 1.0 - G * T_KICK**2 / 2, -G * T_KICK + KICK, t - T_KICK
    return h1 + v1 * s - G * s * s / 2


def first_bounce() -> float:
    """Time of the first bounce, s: the fall after the kick reaches h = 0."""
    h1, v1 = 1.0 - G * T_KICK**2 / 2, -G * T_KICK + KICK
    return T_KICK + (v1 + math.sqrt(v1 * v1 + 2 * G * h1)) / G


def bounce_times(n: int) -> list[float]:
    """The first ``n`` analytic bounce times, s: each flight lasts 2 v / g, v shrinking by e."""
    tb = first_bounce()
    v = E * G * (tb - T_KICK) - E * (-G * T_KICK + KICK)  # e times the impact speed
    times = [tb]
    for _ in range(n - 1):
        tb += 2 * v / G
        times.append(tb)
        v *= E
    return times


def ball_block(path, **options) -> FMUBlock:
    """The ball in this process unless told otherwise: the tests read its stepper's events."""
    return FMUBlock(str(path), dt=DT, **{"isolate": False} | options)


def run_ball(path, duration=1.5, **options):
    d = Diagram()
    block = d.add("ball", ball_block(path, **options))
    d.record("ball.h", "ball.v", "ball.bounces")
    return Simulator(d).run(duration), block


def bounces_from_outputs(results) -> list[float]:
    """The bounce times the recorded outputs imply, s (no access to the block's solver).

    At the first communication point after a bounce, (h, v) lie on the parabola
    that left the floor with speed v_b = sqrt(v² + 2 g h) a time (v_b - v)/g earlier.
    """
    b, h, v = (results[f"ball.{s}"][:, 0] for s in ("bounces", "h", "v"))
    times = []
    for k in range(1, len(b)):
        if b[k] > b[k - 1]:
            vb = math.sqrt(v[k] ** 2 + 2 * G * h[k])
            times.append(results.t[k] - (vb - v[k]) / G)
    return times


METHODS = [
    pytest.param({}, id="dopri5-default"),
    pytest.param({"solver": "dopri5", **TIGHT}, id="dopri5-tight"),
    pytest.param({"solver": "dop853", **TIGHT}, id="dop853-tight"),
    pytest.param({"solver": "rk4", "substeps": SUBSTEPS}, id="rk4"),
]


@pytest.mark.parametrize("options", METHODS)
def test_the_time_event_is_hit_exactly(ball_fmu, options):
    results, block = run_ball(ball_fmu, **options)
    before = [
        abs(h - exact_height(t))
        for t, h in zip(results.t, results["ball.h"][:, 0], strict=True)
        if t < first_bounce()
    ]
    assert len(before) > 50
    assert max(before) < 1e-12
    assert block._run.stepper.events[0] == (T_KICK, "time")  # the interval ended on it


@pytest.mark.parametrize("options", METHODS)
def test_bounces_are_located_at_the_analytic_times(ball_fmu, options):
    results, block = run_ball(ball_fmu, duration=3.4, **options)
    located = [t for t, kind in block._run.stepper.events if kind == "state"]
    assert len(located) == BOUNCES
    errors = [abs(a - b) for a, b in zip(located, bounce_times(BOUNCES), strict=True)]
    assert max(errors) < 1e-9, errors
    assert errors[0] < 1e-11  # one root location after an exact parabola
    seen = bounces_from_outputs(results)  # what a user sees in the outputs agrees
    errors = [abs(a - b) for a, b in zip(seen, bounce_times(BOUNCES), strict=True)]
    assert len(seen) == BOUNCES
    assert max(errors) < 1e-9, errors
    assert results["ball.bounces"][-1, 0] == BOUNCES


def test_a_bounce_counts_at_the_first_communication_point_after_it(ball_fmu):
    results, _ = run_ball(ball_fmu)
    bounces = results["ball.bounces"][:, 0]
    k = next(i for i, b in enumerate(bounces) if b >= 1)
    assert results.t[k - 1] < first_bounce() <= results.t[k]
    assert results["ball.v"][k, 0] > 0  # bouncing up, slower: restitution 0.8
    assert results["ball.h"][:, 0].min() >= -1e-9  # never below the floor (located, not seen late)


def test_the_solver_s_work_and_steps(ball_fmu):
    _, block = run_ball(ball_fmu, solver="dopri5", substeps=3)
    stepper = block._run.stepper
    accepted, _, rhs, crossings = stepper.stats[:4]
    steps = round(1.5 / DT)
    assert accepted >= 3 * steps  # substeps bound the adaptive step: dt/3 at most
    assert rhs >= 6 * accepted and crossings >= accepted
    assert stepper.event_count == len(stepper.events) == 3  # the kick and two bounces


def test_rk4_keeps_fixed_steps(ball_fmu):
    _, block = run_ball(ball_fmu, solver="rk4", substeps=SUBSTEPS)
    accepted, rejected = block._run.stepper.stats[:2]
    steps = round(1.5 / DT)
    assert rejected == 0
    # SUBSTEPS per step, plus the intervals the kick and the bounces split
    assert SUBSTEPS * steps <= accepted <= SUBSTEPS * steps + 3 * SUBSTEPS


def test_a_terminate_request_from_the_event_update_ends_the_run(ball_fmu):
    d = Diagram()
    d.add("ball", ball_block(ball_fmu, start_values={"max_bounces": 2}))
    d.record("ball.bounces")
    results = Simulator(d, fused=False).run(10.0)
    assert results.status == "stopped"
    assert results.metadata["stopped_by"] == "ball"
    assert "terminateSimulation" in results.metadata["stop_reason"]
    assert results["ball.bounces"][-1, 0] == 1.0  # the second bounce ended the step
    stop = results.metadata["stop_time"]
    second = bounce_times(2)[1]
    assert second - DT < stop <= second  # the tick whose step located the second bounce
    assert f"{second:g}" in results.metadata["stop_reason"]  # at the located bounce


@pytest.mark.parametrize("isolate", [False, True], ids=["in-process", "isolated"])
def test_derivatives_that_are_not_finite_name_the_fmu_and_the_state(ball_fmu, isolate):
    d = Diagram()
    # dop853: the child process of an isolated block takes the solver parameters too
    d.add(
        "ball",
        ball_block(ball_fmu, start_values={"g": math.nan}, solver="dop853", isolate=isolate),
    )
    d.record("ball.h")
    with pytest.raises(BlockFailure) as failure:
        Simulator(d).run(0.1)
    message = str(failure.value)
    assert "block 'ball'" in message and "FMUSolverError" in message
    assert "FMU ball.fmu: the dop853 integration" in message
    assert "der(v) is not finite" in message
    cause = failure.value.__cause__
    assert isinstance(cause, FMUSolverError) and cause.status == -3


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"solver": "euler"}, "solver must be one of dopri5, dop853, rk4"),
        ({"rtol": 0.0}, "rtol must be a positive number"),
        ({"atol": -1e-9}, "atol must be a positive number"),
        ({"rtol": math.inf}, "rtol must be a positive number"),
        ({"rtol": 1e-16}, "below what float64 resolves"),
    ],
)
def test_solver_parameters_are_checked(ball_fmu, options, match):
    with pytest.raises(ParameterError, match=match):
        ball_block(ball_fmu, **options)


def test_a_diagram_file_chooses_the_solver(ball_fmu):
    from blocks.diagram_file import load_text

    text = f"""
name: ball_in_yaml
base_step: {DT}
duration: 1.0
parameters:
  tol: 1e-10
blocks:
  ball:
    type: fmu
    path: {ball_fmu}
    dt: {DT}
    solver: dop853
    rtol: tol
    atol: 1e-12
    isolate: false          # the test reads the stepper, which lives in this process
record: [ball.h]
"""
    loaded = load_text(text)
    block = loaded.diagram.blocks["ball"]
    assert (block.solver, block.rtol, block.atol) == ("dop853", 1e-10, 1e-12)
    assert block.parameters()["solver"] == "dop853"
    Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    stepper = block._run.stepper
    assert (stepper.solver, stepper.rtol, stepper.atol) == ("dop853", 1e-10, 1e-12)
    assert [kind for _, kind in stepper.events] == ["time", "state"]
