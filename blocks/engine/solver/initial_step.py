"""The starting step size of an adaptive method (part of the integrator source).

The algorithm of Hairer, Nørsett & Wanner, *Solving ODE I*, II.4 ("Starting
step size"), with ‖·‖ the RMS norm weighted by sc = atol + rtol |y0|:

1. d0 = ‖y0‖, d1 = ‖f0‖; h0 = 0.01 d0 / d1, or 1e-6 s if either is below 1e-5.
2. One explicit Euler step y1 = y0 + h0 f0; d2 = ‖f(t0 + h0, y1) - f0‖ / h0,
   an estimate of the second derivative.
3. h1 = (0.01 / max(d1, d2))^(1/(q+1)) (q + 1 = 5 for Dormand–Prince, 8 for
   DOP853), or max(1e-6, 1e-3 h0) if both are below 1e-15.
4. h = min(100 h0, h1), never above max_step nor the interval t1 - t0.
"""

import math

import numpy as np

from blocks.engine.solver.constants import (
    INIT_DEFAULT_STEP,
    INIT_FLAT_DERIVATIVE,
    INIT_SMALL_NORM,
    W_SCRATCH,
    W_SQUARES,
    W_STAGE,
)
from blocks.engine.solver.hooks import rhs
from blocks.engine.solver.rows import row_sum


def initial_step(
    t0: float,
    y: np.ndarray,
    W: np.ndarray,
    args: object,
    rtol: float,
    atol: float,
    h_max: float,
    exponent: float,
    stats: np.ndarray,
) -> float:
    """A first step size (s) from y0, f0 = W[0] and one trial Euler step.

    ``exponent`` is 1/(q+1) for an error estimate of order q; ``h_max`` already
    includes the interval length. Uses W[1] and the scratch rows; one rhs call.
    """
    f0 = W[0]
    f1 = W[1]
    y1 = W[W_STAGE]
    sq = W[W_SQUARES]
    scale = W[W_SCRATCH]
    size = y.size
    for i in range(y.shape[0]):
        scale[i] = atol + rtol * np.abs(y[i])
        r = y[i] / scale[i]
        sq[i] = r * r
    d0 = math.sqrt(row_sum(sq) / size)
    for i in range(y.shape[0]):
        r = f0[i] / scale[i]
        sq[i] = r * r
    d1 = math.sqrt(row_sum(sq) / size)
    small = d0 < INIT_SMALL_NORM or d1 < INIT_SMALL_NORM
    h0 = min(INIT_DEFAULT_STEP if small else 0.01 * d0 / d1, h_max)
    if not h0 > 0.0:  # f0 overflowed (d1 infinite) or is NaN: try the default, fail there
        h0 = min(INIT_DEFAULT_STEP, h_max)
    for i in range(y.shape[0]):
        y1[i] = y[i] + h0 * f0[i]
    rhs(t0 + h0, y1, args, f1)
    stats[2] += 1
    for i in range(y.shape[0]):
        r = (f1[i] - f0[i]) / scale[i]
        sq[i] = r * r
    d2 = math.sqrt(row_sum(sq) / size) / h0
    if not math.isfinite(d2):
        return min(h0 * 1e-3, h_max)
    top = max(d1, d2)
    if top <= INIT_FLAT_DERIVATIVE:
        h1 = max(INIT_DEFAULT_STEP, h0 * 1e-3)
    else:
        h1 = (0.01 / top) ** exponent
    return min(100.0 * h0, h1, h_max)
