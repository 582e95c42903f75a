"""Butcher tableaus of the two embedded Runge–Kutta pairs, as float arrays.

The coefficients are published mathematics (Dormand & Prince 1980 for the 5(4)
pair, with Shampine's 4th-order continuous extension; Hairer's DOP853 8(5,3)
with its 7th-order continuous extension, Hairer, Nørsett & Wanner, *Solving
Ordinary Differential Equations I*, II.5 and II.6). Rather than typing some 300
long decimals in again they are read from scipy's installed tables at import
time; ``tableau_source`` renders them as literal ``np.array`` assignments, which
is how they enter the integrator source text (numba freezes global arrays into
the compiled code as constants).

Layout (0-based stage index j, so k_{j+1} in the papers' numbering):

- ``DP_C[j]``, ``DP_A[s, j]`` (7 × 7): Dormand–Prince nodes and stage matrix;
  row 6 is the 5th-order weights b (stage 7 is f at the new state, FSAL).
- ``DP_E[j]`` (7): the difference of the 5th and 4th-order weights (its sign
  does not matter, the error norm squares it).
- ``DP_P[j, m]`` (7 × 4): dense output b_j(θ) = Σ_m DP_P[j, m] θ^(m+1).
- ``D8_C``, ``D8_A`` (16 × 16): DOP853 nodes and stage matrix; rows 0..11 the
  12 stages, row 12 the 8th-order weights (stage 13 is f at the new state),
  rows 13..15 the three extra stages of the dense output.
- ``D8_E5``, ``D8_E3`` (13): the 5th and 3rd-order error estimators.
- ``D8_D`` (4 × 16): the dense-output coefficients of θ-powers 4..7.
"""

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _d853
from scipy.integrate._ivp.rk import RK45 as _RK45


def _dormand_prince() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(C, A, E, P) of the Dormand–Prince 5(4) pair, with the FSAL stage as row 6."""
    c = np.append(np.asarray(_RK45.C, dtype=float), 1.0)
    a = np.zeros((7, 7))
    a[:6, :5] = _RK45.A
    a[6, :6] = _RK45.B
    e = np.asarray(_RK45.E, dtype=float).copy()
    p = np.asarray(_RK45.P, dtype=float).copy()
    return c, a, e, p


DP_C, DP_A, DP_E, DP_P = _dormand_prince()
D8_C = np.asarray(_d853.C, dtype=float).copy()
D8_A = np.asarray(_d853.A, dtype=float).copy()
D8_E5 = np.asarray(_d853.E5, dtype=float).copy()
D8_E3 = np.asarray(_d853.E3, dtype=float).copy()
D8_D = np.asarray(_d853.D, dtype=float).copy()

TABLE_NAMES: tuple[str, ...] = (
    "DP_C",
    "DP_A",
    "DP_E",
    "DP_P",
    "D8_C",
    "D8_A",
    "D8_E5",
    "D8_E3",
    "D8_D",
)


def _check() -> None:
    """The consistency conditions the integrator relies on (row sums are the nodes)."""
    if DP_A.shape != (7, 7) or DP_P.shape != (7, 4) or DP_E.shape != (7,):
        raise RuntimeError("unexpected shape of scipy's Dormand-Prince tables")
    if D8_A.shape != (16, 16) or D8_D.shape != (4, 16) or D8_E5.shape != (13,):
        raise RuntimeError("unexpected shape of scipy's DOP853 tables")
    if np.max(np.abs(DP_A.sum(axis=1) - DP_C)) > 1e-14:
        raise RuntimeError("Dormand-Prince stage rows do not sum to the nodes")
    if np.max(np.abs(D8_A.sum(axis=1) - D8_C)) > 1e-12:
        raise RuntimeError("DOP853 stage rows do not sum to the nodes")
    if D8_C[11] != 1.0 or D8_C[12] != 1.0 or DP_C[5] != 1.0:
        raise RuntimeError("the last stages are expected at the end of the step")


_check()


def _literal(values: np.ndarray) -> str:
    """``values`` as a nested-list literal of exactly round-tripping floats."""
    if values.ndim == 1:
        return "[" + ", ".join(repr(float(v)) for v in values) + "]"
    rows = ",\n    ".join(_literal(row) for row in values)
    return "[\n    " + rows + ",\n]"


def tableau_source() -> str:
    """Python assignments ``NAME = np.array(...)`` of every table, for the solver source."""
    lines = ["# Butcher tableaus (blocks.engine.solver.tableaus), exact float literals."]
    for name in TABLE_NAMES:
        lines.append(name + " = np.array(" + _literal(globals()[name]) + ")")
    return "\n".join(lines) + "\n"
