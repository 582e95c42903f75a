"""The statuses other than REACHED and CROSSED, each on a problem that must produce it."""

import math

import numpy as np
import pytest

from blocks.engine.solver import (
    DOP853,
    DOPRI5,
    METHODS,
    NOT_FINITE,
    REACHED,
    RK4,
    STATUS_MESSAGES,
    STEP_TOO_SMALL,
    STIFF,
    TOO_MANY_STEPS,
    bind_python,
)


def van_der_pol(t, y, mu, out):
    out[0] = y[1]
    out[1] = mu * (1.0 - y[0] ** 2) * y[1] - y[0]


def robertson(t, y, args, out):
    """Robertson's chemical kinetics, the classic stiff test problem."""
    out[0] = -0.04 * y[0] + 1e4 * y[1] * y[2]
    out[1] = 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2
    out[2] = 3e7 * y[1] ** 2


def square(t, y, args, out):
    """y' = y², y(0) = 1: y = 1/(1 - t), infinite at t = 1."""
    out[0] = y[0] ** 2


def root_of_remaining(t, y, args, out):
    """y' = sqrt(1 - t): NaN past t = 1, whatever the step."""
    out[0] = math.sqrt(1.0 - t) if t <= 1.0 else math.nan


def no_surfaces(t, y, args, out):
    """No zero-crossing surfaces."""


def run(rhs, method, y0, t1, args=None, h=0.0, rtol=1e-6, atol=1e-9, max_steps=10**6):
    y = np.array(y0, dtype=float)
    stats = np.zeros(4, dtype=np.int64)
    empty = np.zeros(0)
    status, t_end, h_next = bind_python(rhs, no_surfaces).advance(
        method, 0.0, t1, y, h, args, rtol, atol, math.inf, empty, empty, stats, max_steps
    )
    return status, t_end, h_next, y, stats


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_stiff_van_der_pol_is_refused_early(method):
    status, t_end, _, y, stats = run(van_der_pol, method, [2.0, 0.0], 3000.0, args=1000.0)
    assert status == STIFF
    assert stats[0] + stats[1] < 200  # refused, not crawled through (~1e6 steps to the end)
    assert 0.0 < t_end < 1.0 and np.all(np.isfinite(y))


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_stiff_robertson_is_refused_early(method):
    status, _, _, _, stats = run(robertson, method, [1.0, 0.0, 0.0], 1e5)
    assert status == STIFF and stats[0] + stats[1] < 200


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_mildly_nonlinear_problem_is_not_stiff(method):
    status, *_ = run(van_der_pol, method, [2.0, 0.0], 20.0, args=5.0)
    assert status == REACHED


def test_rk4_overflow_past_a_blow_up_is_not_finite():
    status, t_end, h_next, y, _stats = run(square, RK4, [1.0], 2.0, h=0.1)
    assert status == NOT_FINITE
    assert h_next == 0.1
    assert 1.0 <= t_end < 2.0 and math.isfinite(y[0]) and y[0] > 1e6  # the last good state


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_adaptive_blow_up_stops_at_the_singularity(method):
    """The adaptive steps shrink with 1 - t; they end too small, near t = 1, never past 2."""
    status, t_end, h_next, y, _ = run(square, method, [1.0], 2.0)
    assert status == STEP_TOO_SMALL
    assert abs(t_end - 1.0) < 1e-5 and y[0] > 1e10 and math.isfinite(y[0])
    assert h_next < 10 * 2.3e-16 * 1.0 * 1.01


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_adaptive_nan_derivative_is_not_finite_once_the_step_cannot_shrink(method):
    status, t_end, _, y, stats = run(root_of_remaining, method, [0.0], 2.0)
    assert status == NOT_FINITE
    assert 1.0 - 1e-12 < t_end <= 1.0
    assert abs(y[0] - 2.0 / 3.0) < 1e-6  # ∫0^1 sqrt(1 - t) dt
    assert stats[1] > 0


def test_rk4_nan_derivative_is_not_finite_at_once():
    status, t_end, _, _, stats = run(root_of_remaining, RK4, [0.0], 2.0, h=0.1)
    assert status == NOT_FINITE and abs(t_end - 1.0) < 1e-12 and stats[1] == 0


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
def test_not_finite_at_the_start(method):
    status, t_end, _, _, stats = run(lambda t, y, a, out: out.fill(math.inf), method, [1.0], 1.0)
    assert (status, t_end) == (NOT_FINITE, 0.0) and stats[2] == 1


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
def test_too_many_steps(method):
    status, t_end, _, y, stats = run(
        van_der_pol, method, [2.0, 0.0], 20.0, args=5.0, h=0.01, max_steps=10
    )
    assert status == TOO_MANY_STEPS
    assert stats[0] + stats[1] == 10 and 0.0 < t_end < 20.0 and np.all(np.isfinite(y))


def test_empty_interval_is_reached_at_once():
    status, t_end, h_next, y, stats = run(square, DOPRI5, [1.0], 0.0, h=0.5)
    assert (status, t_end, h_next, y[0]) == (REACHED, 0.0, 0.5, 1.0)
    assert stats.tolist() == [0, 0, 1, 0]


def test_every_status_has_a_sentence_and_every_method_a_name():
    assert METHODS == {"rk4": RK4, "dopri5": DOPRI5, "dop853": DOP853}
    assert set(STATUS_MESSAGES) == {0, 1, -1, -2, -3, -4, -5}  # -5: Zeno, of the interval loop
    assert all(text.endswith(".") and len(text) > 30 for text in STATUS_MESSAGES.values())


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_stiffness_counters_carry_across_calls_in_stats_4_and_5(method):
    """Tick intervals of 5 ms take 3 or 4 stability-limited steps each (h ≈ 1.2 ms): only
    counters kept from call to call (a stats array of length 6) see 15 stiff steps."""
    solver = bind_python(van_der_pol, no_surfaces)
    empty = np.zeros(0)
    outcome = {}
    for length in (4, 6):
        y = np.array([2.0, 0.0])
        stats = np.zeros(length, dtype=np.int64)
        h, status, tick = 0.0, REACHED, 0
        while status == REACHED and tick < 200:
            t0, t1 = tick * 5e-3, (tick + 1) * 5e-3
            status, _, h = solver.advance(
                method, t0, t1, y, h, 1000.0, 1e-6, 1e-9, math.inf, empty, empty, stats, 1000
            )
            tick += 1
        outcome[length] = (status, tick)
    assert outcome[4] == (REACHED, 200)
    assert outcome[6][0] == STIFF and outcome[6][1] < 20
