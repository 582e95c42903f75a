"""Each method against closed-form solutions: decay, the harmonic oscillator, RK4's order."""

import itertools
import math

import numpy as np
import pytest

from blocks.engine.solver import DOP853, DOPRI5, REACHED, RK4, bind_python


def decay(t, y, args, out):
    """y' = -y."""
    out[0] = -y[0]


def oscillator(t, y, args, out):
    """x'' = -x as (x, v)."""
    out[0] = y[1]
    out[1] = -y[0]


def no_surfaces(t, y, args, out):
    """No zero-crossing surfaces."""


def integrate(rhs, method, y0, t1, h=0.0, rtol=1e-10, atol=1e-12):
    """(status, y(t1), stats) of one advance call from t = 0."""
    solver = bind_python(rhs, no_surfaces)
    y = np.array(y0, dtype=float)
    stats = np.zeros(4, dtype=np.int64)
    empty = np.zeros(0)
    status, t_end, _ = solver.advance(
        method, 0.0, t1, y, h, None, rtol, atol, math.inf, empty, empty, stats, 10**6
    )
    assert t_end == t1
    return status, y, stats


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
@pytest.mark.parametrize("rtol", [1e-6, 1e-10])
def test_adaptive_decay_within_tolerance(method, rtol):
    status, y, _ = integrate(decay, method, [1.0], 3.0, rtol=rtol, atol=rtol * 1e-3)
    assert status == REACHED
    exact = math.exp(-3.0)
    assert abs(y[0] - exact) <= 10 * rtol * exact


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
@pytest.mark.parametrize("rtol", [1e-7, 1e-11])
def test_adaptive_oscillator_within_tolerance(method, rtol):
    status, y, _ = integrate(oscillator, method, [1.0, 0.0], 10.0, rtol=rtol, atol=rtol)
    assert status == REACHED
    exact = np.array([math.cos(10.0), -math.sin(10.0)])
    # The global error of ten time units of a neutrally stable oscillation.
    assert np.max(np.abs(y - exact)) <= 10 * rtol * 10.0


def test_rk4_decay_and_oscillator():
    _, y, stats = integrate(decay, RK4, [1.0], 3.0, h=0.01)
    assert abs(y[0] - math.exp(-3.0)) < 1e-10
    assert stats[0] == 300 and stats[2] == 4 * 300
    _, y, _ = integrate(oscillator, RK4, [1.0, 0.0], 10.0, h=0.01)
    assert np.max(np.abs(y - [math.cos(10.0), -math.sin(10.0)])) < 1e-9


def test_rk4_global_error_is_fourth_order():
    errors = []
    for h in (0.2, 0.1, 0.05):
        _, y, _ = integrate(oscillator, RK4, [1.0, 0.0], 10.0, h=h)
        errors.append(np.max(np.abs(y - [math.cos(10.0), -math.sin(10.0)])))
    for coarse, fine in itertools.pairwise(errors):
        assert 14.0 < coarse / fine < 18.0


def test_rk4_step_count_rounds_near_integers():
    """n = ceil((t1 - t0)/h - 1e-9): 0.3 / 0.1 takes 3 steps, not 4; a remainder adds one."""
    _, _, stats = integrate(decay, RK4, [1.0], 0.3, h=0.1)
    assert stats[0] == 3
    _, _, stats = integrate(decay, RK4, [1.0], 0.31, h=0.1)
    assert stats[0] == 4


def test_adaptive_lands_on_t1_and_respects_max_step():
    solver = bind_python(oscillator, no_surfaces)
    y = np.array([1.0, 0.0])
    stats = np.zeros(4, dtype=np.int64)
    empty = np.zeros(0)
    status, t_end, h_next = solver.advance(
        DOPRI5, 0.0, 1.0, y, 0.0, None, 1e-3, 1e-6, 0.01, empty, empty, stats, 10**6
    )
    assert (status, t_end) == (REACHED, 1.0)
    assert stats[0] >= 100  # no step above max_step = 0.01
    assert h_next <= 0.01 * 10


def test_proposed_step_carries_over_between_calls():
    """Two calls, the second from the first's h_next, cost about what one call costs."""
    solver = bind_python(oscillator, no_surfaces)
    empty = np.zeros(0)

    def run(y, t0, t1, h, stats):
        return solver.advance(
            DOPRI5, t0, t1, y, h, None, 1e-8, 1e-10, math.inf, empty, empty, stats, 10**6
        )

    whole = np.zeros(4, dtype=np.int64)
    y_whole = np.array([1.0, 0.0])
    run(y_whole, 0.0, 2.0, 0.0, whole)
    first = np.zeros(4, dtype=np.int64)
    second = np.zeros(4, dtype=np.int64)
    y = np.array([1.0, 0.0])
    _, _, h = run(y, 0.0, 1.0, 0.0, first)
    run(y, 1.0, 2.0, h, second)
    # f(t0), the starting step's trial and 6 per step; the second call needs no starting step.
    assert first[2] == 2 + 6 * (first[0] + first[1])
    assert second[2] == 1 + 6 * (second[0] + second[1])
    assert first[0] + first[1] + second[0] + second[1] <= whole[0] + whole[1] + 2
    assert np.max(np.abs(y - [math.cos(2.0), -math.sin(2.0)])) < 1e-7
