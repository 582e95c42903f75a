"""The classical 4th-order Runge–Kutta method with a fixed step (part of the integrator source).

The interval is cut into n = max(1, ceil((t1 - t0)/h - 1e-9)) equal steps, so
that the last one lands on t1 exactly and a ratio that is an integer up to
rounding does not add a sliver of a step. f at each step's end is the next
step's k1 and, with the state, the right end of the Hermite interpolant that
locates zero crossings: 4 rhs calls per step.
"""

import math

import numpy as np

from blocks.engine.solver.constants import (
    CROSSED,
    N_WORK,
    NOT_FINITE,
    REACHED,
    TOO_MANY_STEPS,
    W_STAGE,
    W_YNEW,
)
from blocks.engine.solver.events import any_crossed, settle_crossing, take_references
from blocks.engine.solver.hooks import crossings, rhs
from blocks.engine.solver.rows import all_finite, copy_rows, rk4_sum


def advance_rk4(
    method: int,
    t0: float,
    t1: float,
    y: np.ndarray,
    h: float,
    args: object,
    max_step: float,
    g: np.ndarray,
    crossed: np.ndarray,
    stats: np.ndarray,
    max_steps: int,
    band: np.ndarray,
) -> tuple[int, float, float]:
    """Integrate y in place from t0 to t1 with fixed RK4 steps of at most h (see ``advance``).

    ``method`` is RK4, passed on as a run-time value so that numba compiles the
    shared crossing code once for all methods, not once more for a literal 0.
    """
    nz = g.shape[0]
    W = np.empty((N_WORK, *y.shape))
    G = np.empty((4, nz))
    rhs(t0, y, args, W[0])
    stats[2] += 1
    if not all_finite(W[0]):
        return NOT_FINITE, t0, h
    if not t1 > t0:
        return REACHED, t0, h
    step = h if h > 0.0 else t1 - t0
    step = min(step, max_step)
    n = max(1, math.ceil((t1 - t0) / step - 1e-9))
    dt = (t1 - t0) / n
    ys = W[W_STAGE]
    ynew = W[W_YNEW]
    t = t0
    for k in range(n):
        if k >= max_steps:
            return TOO_MANY_STEPS, t, h
        last = k == n - 1
        tb = t1 if last else t0 + (k + 1) * dt
        half = 0.5 * dt
        for i in range(y.shape[0]):
            ys[i] = y[i] + half * W[0, i]
        rhs(t + half, ys, args, W[1])
        for i in range(y.shape[0]):
            ys[i] = y[i] + half * W[1, i]
        rhs(t + half, ys, args, W[2])
        for i in range(y.shape[0]):
            ys[i] = y[i] + dt * W[2, i]
        rhs(tb, ys, args, W[3])
        for i in range(y.shape[0]):
            ynew[i] = rk4_sum(y[i], dt, W[0, i], W[1, i], W[2, i], W[3, i])
        stats[2] += 3
        if not all_finite(ynew):
            return NOT_FINITE, t, h
        if not last:
            rhs(tb, ynew, args, W[4])
            stats[2] += 1
            if not all_finite(W[4]):
                return NOT_FINITE, t, h
        stats[0] += 1
        if nz > 0:
            crossings(tb, ynew, args, G[0])
            stats[3] += 1
            if any_crossed(g, G[0]):
                if last:
                    rhs(tb, ynew, args, W[4])
                    stats[2] += 1
                    if not all_finite(W[4]):
                        return NOT_FINITE, t, h
                copy_rows(G[1], g)
                t_star = settle_crossing(
                    method, t, tb, dt, t, tb, y, W, args, g, G, crossed, stats, band, y
                )
                return CROSSED, t_star, h
            copy_rows(g, G[0])
            take_references(g, band)
        copy_rows(y, ynew)
        t = tb
        if not last:
            copy_rows(W[0], W[4])
    return REACHED, t1, h
