"""Row-wise array kernels shared by the integrators (part of the integrator source).

Every kernel but ``rk4_sum`` (one expression, on whatever it is given) loops over
the first axis of its arrays and writes ``out[i]`` from
``y[i]``, ``W[j, i]``: compiled by numba on a 1-D state these are scalars and the
loop is a plain fused loop without temporaries; in Python on an (n, members)
state, or on the (1, n) row view ``bind_python`` passes, each ``y[i]`` is a row
and the same expressions broadcast over it. Sums over all entries add
``row_sum(term)`` row by row (numba's np.sum of a scalar is the scalar), so they
too take one pass and no temporary array. The Python bindings replace
``row_sum`` by a sum in order (``binding.sum_in_order``): numpy's np.sum of a row
adds in pairs, and a sum of the same numbers in another order may differ in the
last bit, where the compiled loop adds them one after the other.

``W`` is the work array of one ``advance`` call: ``W[j]`` (j = 0..15) holds the
stage derivative k_{j+1}; the other rows are named in ``constants``.
"""

import math

import numpy as np


def row_sum(x: np.ndarray) -> float:
    """The sum of the entries of ``x``, one after the other (numba's np.sum: a loop)."""
    return np.sum(x)


def all_finite(x: np.ndarray) -> bool:
    """Whether every entry of ``x`` is finite (an inf or NaN makes the sum non-finite)."""
    return math.isfinite(row_sum(x))


def copy_rows(dst: np.ndarray, src: np.ndarray) -> None:
    """dst[i] = src[i] for every i (an explicit loop compiles faster than slice assignment)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


def rows_equal(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether a[i] == b[i] for every i, entry by entry."""
    for i in range(a.shape[0]):  # noqa: SIM110 - the source holds no generators (numba)
        if np.any(a[i] != b[i]):
            return False
    return True


def combine(out: np.ndarray, y: np.ndarray, h: float, coefs: np.ndarray, W: np.ndarray) -> None:
    """out = y + h * Σ_j coefs[j] k_j: a stage state, with coefs a row A[s, :s] of the tableau.

    (A row, not the matrix and s: numba would compile once more per literal s.)
    """
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(coefs.shape[0]):
            a = coefs[j]
            if a != 0.0:
                acc = acc + a * W[j, i]
        out[i] = y[i] + h * acc


def rk4_sum(y: float, h: float, k1: float, k2: float, k3: float, k4: float) -> float:
    """y + h/6 (k1 + 2 k2 + 2 k3 + k4): the end of one classical RK4 step from its stages.

    One expression, in one order of operations, for every RK4 of the project: the
    solver's (y[i] a float, or a row) and the sampled two-link arm's substeps (each
    component a float, a members array or a traced value), so that both give the
    same bits.
    """
    return y + (h / 6.0) * ((k1 + k4) + 2.0 * (k2 + k3))


def error_squares(
    y: np.ndarray, ynew: np.ndarray, W: np.ndarray, E: np.ndarray, rtol: float, atol: float
) -> float:
    """Σ over all entries of (Σ_j E[j] k_j / sc)², sc = atol + rtol * max(|y|, |ynew|).

    The error estimate of the step is h Σ_j E[j] k_j; the caller applies |h| once.
    One pass, no temporaries (row_sum of a scalar is the scalar in numba).
    """
    total = 0.0
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(E.shape[0]):
            e = E[j]
            if e != 0.0:
                acc = acc + e * W[j, i]
        r = acc / (atol + rtol * np.maximum(np.abs(y[i]), np.abs(ynew[i])))
        total = total + row_sum(r * r)
    return total


def distance_ratio(fa: np.ndarray, fb: np.ndarray, ya: np.ndarray, yb: np.ndarray) -> float:
    """‖fa - fb‖ / ‖ya - yb‖ (Euclidean), an estimate of the dominant |eigenvalue| of ∂f/∂y.

    -1.0 (no estimate) when ya = yb.
    """
    num = 0.0
    den = 0.0
    for i in range(ya.shape[0]):
        df = fa[i] - fb[i]
        dy = ya[i] - yb[i]
        num = num + row_sum(df * df)
        den = den + row_sum(dy * dy)
    if den <= 0.0:
        return -1.0
    return math.sqrt(num / den)
