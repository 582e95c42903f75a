"""The adaptive embedded pairs Dormand–Prince 5(4) and DOP853 (part of the integrator source).

One trial step per method (``_dopri5_trial``, ``_dop853_trial``) and the shared
loop ``advance_embedded`` of step-size control, stiffness detection and zero
crossings; ``stepping`` documents the rules.
"""

import math

import numpy as np

from blocks.engine.solver.constants import (
    CROSSED,
    D853_EXPONENT,
    D853_FAC_MAX,
    D853_FAC_MIN,
    D853_STIFF_BOUND,
    DOP853,
    DOPRI5,
    DP5_EXPONENT,
    DP5_FAC_MAX,
    DP5_FAC_MIN,
    DP5_STIFF_BOUND,
    EPS,
    MIN_STEP_EPS,
    N_WORK,
    NONFINITE_SHRINK,
    NONSTIFF_RESET,
    NOT_FINITE,
    REACHED,
    SAFETY,
    STEP_TOO_SMALL,
    STIFF,
    STIFF_STEPS,
    STRETCH,
    TOO_MANY_STEPS,
    W_STAGE,
    W_YNEW,
)
from blocks.engine.solver.dense import prepare_dop853_dense
from blocks.engine.solver.events import any_crossed, settle_crossing, take_references
from blocks.engine.solver.hooks import crossings, rhs
from blocks.engine.solver.initial_step import initial_step
from blocks.engine.solver.rows import all_finite, combine, copy_rows, distance_ratio, error_squares
from blocks.engine.solver.tableaus import D8_A, D8_C, D8_E3, D8_E5, DP_A, DP_C, DP_E


def _dopri5_trial(
    t: float,
    tb: float,
    h: float,
    y: np.ndarray,
    W: np.ndarray,
    args: object,
    rtol: float,
    atol: float,
    stats: np.ndarray,
) -> float:
    """One Dormand–Prince step of size h from (t, y), k1 = W[0]; returns the error norm.

    Leaves k2..k7 in W[1..6] (k7 = f(tb, y_new), first same as last), the new state
    in W[W_YNEW] and the stage-6 state (at tb) in W[W_STAGE]. 6 rhs calls.
    """
    ys = W[W_STAGE]
    ynew = W[W_YNEW]
    for s in range(1, 6):
        combine(ys, y, h, DP_A[s, :s], W)
        ts = tb if s == 5 else t + DP_C[s] * h
        rhs(ts, ys, args, W[s])
    combine(ynew, y, h, DP_A[6, :6], W)
    rhs(tb, ynew, args, W[6])
    stats[2] += 6
    return abs(h) * math.sqrt(error_squares(y, ynew, W, DP_E, rtol, atol) / y.size)


def _dop853_trial(
    t: float,
    tb: float,
    h: float,
    y: np.ndarray,
    W: np.ndarray,
    args: object,
    rtol: float,
    atol: float,
    stats: np.ndarray,
) -> float:
    """One DOP853 step of size h from (t, y), k1 = W[0]; returns the error norm.

    Leaves k2..k12 in W[1..11], the new state in W[W_YNEW] and the stage-12 state
    (at tb) in W[W_STAGE]. 11 rhs calls (f at the new state comes after acceptance).
    The error is Hairer's blend of the 5th and 3rd-order estimates,
    |h| e5² / sqrt(N (e5² + 0.01 e3²)) with e5², e3² the sums of scaled squares.
    """
    ys = W[W_STAGE]
    ynew = W[W_YNEW]
    for s in range(1, 12):
        combine(ys, y, h, D8_A[s, :s], W)
        ts = tb if s == 11 else t + D8_C[s] * h
        rhs(ts, ys, args, W[s])
    combine(ynew, y, h, D8_A[12, :12], W)
    stats[2] += 11
    e5 = error_squares(y, ynew, W, D8_E5, rtol, atol)
    e3 = error_squares(y, ynew, W, D8_E3, rtol, atol)
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt(y.size * (e5 + 0.01 * e3))


def step_controls(method: int) -> tuple[float, float, float, float, int, int]:
    """(exponent, fac_min, fac_max, stiffness bound, k_end, k_last) of an embedded method.

    k_end: the row of f at the new state (the next step's k1); k_last: the last stage
    at t + h, which the stiffness test compares with it.
    """
    if method == DOPRI5:
        return DP5_EXPONENT, DP5_FAC_MIN, DP5_FAC_MAX, DP5_STIFF_BOUND, 6, 5
    return D853_EXPONENT, D853_FAC_MIN, D853_FAC_MAX, D853_STIFF_BOUND, 12, 11


def first_step(
    method: int,
    t: float,
    stop: float,
    y: np.ndarray,
    W: np.ndarray,
    h: float,
    args: object,
    rtol: float,
    atol: float,
    max_step: float,
    stats: np.ndarray,
) -> float:
    """The first step from (t, y), f(t, y) = W[0], toward ``stop`` (s): ``h`` if positive,
    else chosen (at most -h when negative); within max_step and at least the minimum step."""
    h_max = min(max_step, stop - t)
    if not h > 0.0:
        if h < 0.0:  # chosen, but at most -h
            h_max = min(h_max, -h)
        exponent = DP5_EXPONENT if method == DOPRI5 else D853_EXPONENT
        h = initial_step(t, y, W, args, rtol, atol, h_max, exponent, stats)
    return max(min(h, max_step), MIN_STEP_EPS * EPS * max(1.0, abs(t)))


def accepted_step(method, t, stop, y, W, h, args, rtol, atol, max_step, stats, budget,
                  counters, persist):  # fmt: skip
    """Trial steps from (t, y), k1 = W[0], toward ``stop`` until one is accepted.

    Returns (status, tb, hs, h_new, last, trials): REACHED with the accepted step's end
    tb, its size hs, the step proposed after it, whether it was cut to land on ``stop``
    (then tb = stop exactly) and the trials it took; or a failing status (STEP_TOO_SMALL,
    NOT_FINITE, TOO_MANY_STEPS once ``budget`` trials are spent) with t and the last
    proposed step. The accepted step leaves its stages in W[0..k_end] (DOP853: f at the
    new state, W[12], only when not ``last``), the new state in W[W_YNEW] and ``y``
    untouched. ``counters`` are the stiffness test's (stiff, non-stiff in a row),
    written to stats[4] and stats[5] when ``persist``.
    """
    exponent, fac_min, fac_max, stiff_bound, k_end, k_last = step_controls(method)
    ynew = W[W_YNEW]
    trials = 0
    rejected = False
    nonfinite = False
    while True:
        if not h >= MIN_STEP_EPS * EPS * max(1.0, abs(t)):  # (a NaN step too)
            return (NOT_FINITE if nonfinite else STEP_TOO_SMALL), t, 0.0, h, False, trials
        if trials >= budget:
            return TOO_MANY_STEPS, t, 0.0, h, False, trials
        remaining = stop - t
        last = remaining <= STRETCH * h and remaining <= max_step
        if last:
            hs = remaining
            tb = stop
        else:
            hs = h
            tb = t + h
        trials += 1
        if method == DOPRI5:
            err = _dopri5_trial(t, tb, hs, y, W, args, rtol, atol, stats)
        else:
            err = _dop853_trial(t, tb, hs, y, W, args, rtol, atol, stats)
        ok = math.isfinite(err) and all_finite(ynew)
        if ok and err <= 1.0 and method == DOP853 and not last:
            rhs(tb, ynew, args, W[12])
            stats[2] += 1
            ok = all_finite(W[12])
        if not ok:
            stats[1] += 1
            rejected = True
            nonfinite = True
            h = hs * NONFINITE_SHRINK
            continue
        nonfinite = False
        if err > 1.0:
            stats[1] += 1
            rejected = True
            h = hs * max(fac_min, SAFETY * err**-exponent)
            continue
        stats[0] += 1
        fac = fac_max if err == 0.0 else min(fac_max, max(fac_min, SAFETY * err**-exponent))
        if rejected:
            fac = min(1.0, fac)
        h_new = hs * fac
        if last and fac >= 1.0 and h > h_new:
            # The step was cut to land on stop: keep proposing the uncut step.
            h_new = h
        if method == DOPRI5 or not last:
            rho = distance_ratio(W[k_end], W[k_last], ynew, W[W_STAGE])
            if hs * rho > stiff_bound:
                counters[1] = 0
                counters[0] += 1
            elif rho >= 0.0:
                counters[1] += 1
                if counters[1] == NONSTIFF_RESET:
                    counters[0] = 0
            if persist:
                stats[4] = counters[0]
                stats[5] = counters[1]
        return REACHED, tb, hs, h_new, last, trials


def advance_embedded(
    method: int,
    t0: float,
    t1: float,
    y: np.ndarray,
    h: float,
    args: object,
    rtol: float,
    atol: float,
    max_step: float,
    g: np.ndarray,
    crossed: np.ndarray,
    stats: np.ndarray,
    max_steps: int,
    band: np.ndarray,
) -> tuple[int, float, float]:
    """Integrate y in place from t0 toward t1 with DOPRI5 or DOP853 (see ``advance``)."""
    nz = g.shape[0]
    W = np.empty((N_WORK, *y.shape))
    G = np.empty((4, nz))
    ynew = W[W_YNEW]
    t = t0
    rhs(t, y, args, W[0])
    stats[2] += 1
    if not all_finite(W[0]):
        return NOT_FINITE, t, h
    if not t1 > t0:
        return REACHED, t, h
    k_end = step_controls(method)[4]
    h = first_step(method, t, t1, y, W, h, args, rtol, atol, max_step, stats)
    # The stiffness counters run on across calls (tick intervals) when stats has room for
    # them (entries 4 and 5): a stiff run may take fewer steps than STIFF_STEPS per call.
    persist = stats.shape[0] >= 6
    counters = np.zeros(2, dtype=np.int64)
    if persist:
        counters[0] = stats[4]
        counters[1] = stats[5]
    budget = max_steps
    while True:
        status, tb, hs, h_new, last, trials = accepted_step(
            method, t, t1, y, W, h, args, rtol, atol, max_step, stats, budget, counters, persist
        )
        budget -= trials
        if status != REACHED:
            return status, t, h_new
        if nz > 0:
            crossings(tb, ynew, args, G[0])
            stats[3] += 1
            if any_crossed(g, G[0]):
                if not dense_ready(method, last, tb, hs, t, y, W, args, stats):
                    return NOT_FINITE, t, h_new
                copy_rows(G[1], g)
                t_star = settle_crossing(method, t, tb, hs, t, tb, y, W, args, g, G, crossed,
                                         stats, band, y)  # fmt: skip
                return CROSSED, t_star, h_new
            copy_rows(g, G[0])
            take_references(g, band)
        for i in range(y.shape[0]):
            y[i] = ynew[i]
            W[0, i] = W[k_end, i]
        t = tb
        if counters[0] >= STIFF_STEPS:
            return STIFF, t, h_new
        if last:
            return REACHED, t, h_new
        h = min(h_new, max_step)


def dense_ready(method, last, tb, hs, ta, y0, W, args, stats) -> bool:  # fmt: skip
    """Make the accepted step (ta, y0) -> (tb, W[W_YNEW]) ready for ``dense_state``.

    DOPRI5 needs nothing; DOP853 its 3 extra stages, and f at the new state first when
    the step was ``last`` (landed, so not evaluated). False if that f is not finite.
    """
    if method != DOP853:
        return True
    if last:
        rhs(tb, W[W_YNEW], args, W[12])
        stats[2] += 1
        if not all_finite(W[12]):
            return False
    prepare_dop853_dense(ta, hs, y0, W, args, stats)
    return True
