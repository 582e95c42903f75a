"""Dense output: the state at any time inside an accepted step (part of the integrator source).

A step goes from (ta, y0) to (ta + h, y1); θ = (t - ta) / h ∈ [0, 1].

- RK4: the cubic Hermite interpolant through y0, f0 = k1 = W[0] and y1,
  f1 = f(ta + h, y1) = W[4] (3rd order, C¹ across steps).
- Dormand–Prince 5(4): Shampine's 4th-order continuous extension,
  y(θ) = y0 + h Σ_j b_j(θ) k_j with b_j(θ) = Σ_m DP_P[j, m] θ^(m+1), stages W[0..6].
- DOP853: the 7th-order continuous extension of Hairer's DOP853 (II.6 of
  Hairer, Nørsett & Wanner), written with s = θ, s' = 1 - θ as
  y(θ) = y0 + s(r1 + s'(r2 + s(r3 + s'(r4 + s(r5 + s'(r6 + s r7)))))),
  r1 = y1 - y0, r2 = h f0 - r1, r3 = 2 r1 - h (f0 + f1), and r4..r7 = h D k over
  the 16 stages (13 of the step, f1 = k13 included, plus 3 extra ones), which
  ``prepare_dop853_dense`` computes into W[16..19] once per located step.
"""

import numpy as np

from blocks.engine.solver.constants import (
    DOP853,
    DOPRI5,
    W_DENSE_COEF,
    W_STAGE,
)
from blocks.engine.solver.hooks import rhs
from blocks.engine.solver.rows import combine
from blocks.engine.solver.tableaus import D8_A, D8_C, D8_D, DP_P


def dense_state(
    method: int,
    theta: float,
    h: float,
    y0: np.ndarray,
    y1: np.ndarray,
    W: np.ndarray,
    out: np.ndarray,
) -> None:
    """Write the state at fraction ``theta`` of the step (ta, y0) -> (ta + h, y1) into ``out``.

    ``out`` may not be ``y0`` or ``y1``. For DOP853, ``prepare_dop853_dense`` must
    have run on this step. (One function for the three methods: numba compiles
    each function separately, at a cost per function.)
    """
    s = theta
    s1 = 1.0 - theta
    if method == DOPRI5:
        # The weights b_j(θ), the same for every component (one array expression: in Python
        # four operations on the 7 weights, not 28 on scalars), then their sum written out,
        # in order: k2's weight is 0 at every θ (DP_P's row 1).
        b = s * (DP_P[:, 0] + s * (DP_P[:, 1] + s * (DP_P[:, 2] + s * DP_P[:, 3])))
        b0, b2, b3, b4, b5, b6 = b[0], b[2], b[3], b[4], b[5], b[6]
        for i in range(y0.shape[0]):
            acc = b0 * W[0, i] + b2 * W[2, i] + b3 * W[3, i] + b4 * W[4, i] + b5 * W[5, i]
            out[i] = y0[i] + h * (acc + b6 * W[6, i])
    elif method == DOP853:
        r4 = W[W_DENSE_COEF]
        r5 = W[W_DENSE_COEF + 1]
        r6 = W[W_DENSE_COEF + 2]
        r7 = W[W_DENSE_COEF + 3]
        for i in range(y0.shape[0]):
            r1 = y1[i] - y0[i]
            hf0 = h * W[0, i]
            r2 = hf0 - r1
            r3 = 2.0 * r1 - (hf0 + h * W[12, i])
            inner = r4[i] + s * (r5[i] + s1 * (r6[i] + s * r7[i]))
            out[i] = y0[i] + s * (r1 + s1 * (r2 + s * (r3 + s1 * inner)))
    else:
        h00 = (1.0 + 2.0 * s) * s1 * s1
        h01 = s * s * (3.0 - 2.0 * s)
        h10 = h * s * s1 * s1
        h11 = -h * s * s * s1
        for i in range(y0.shape[0]):
            out[i] = h00 * y0[i] + h01 * y1[i] + (h10 * W[0, i] + h11 * W[4, i])


def prepare_dop853_dense(
    ta: float, h: float, y0: np.ndarray, W: np.ndarray, args: object, stats: np.ndarray
) -> None:
    """Evaluate the 3 extra stages k14..k16 of a DOP853 step and r4..r7 = h D k into W[16..19].

    Needs k1..k13 in W[0..12] (k13 = f at the step's end). Three rhs evaluations.
    """
    ys = W[W_STAGE]
    for s in range(13, 16):
        combine(ys, y0, h, D8_A[s, :s], W)
        rhs(ta + D8_C[s] * h, ys, args, W[s])
    stats[2] += 3
    for m in range(4):
        r = W[W_DENSE_COEF + m]
        for i in range(y0.shape[0]):
            acc = 0.0
            for j in range(16):
                d = D8_D[m, j]
                if d != 0.0:
                    acc = acc + d * W[j, i]
            r[i] = h * acc
