"""The Figure 1 filters built directly from python-control, as closed-form references."""

from __future__ import annotations

import control
import numpy as np

from blocks.library import LTI


def impedance_system(M: float = 1.0, B: float = 10.0, K: float = 25.0) -> control.StateSpace:
    """(M s² + B s + K)⁻¹ per axis, two axes; outputs xa, ẋa, ẍa (each of width 2)."""
    A = np.zeros((4, 4))
    Bm = np.zeros((4, 2))
    C = np.zeros((6, 4))
    D = np.zeros((6, 2))
    for axis in range(2):
        i = 2 * axis
        A[i, i + 1] = 1.0
        A[i + 1, i] = -K / M
        A[i + 1, i + 1] = -B / M
        Bm[i + 1, axis] = 1.0 / M
        C[axis, i] = 1.0
        C[2 + axis, i + 1] = 1.0
        C[4 + axis, i] = -K / M
        C[4 + axis, i + 1] = -B / M
        D[4 + axis, axis] = 1.0 / M
    return control.ss(A, Bm, C, D)


def impedance_block(dt: float = 0.001, method: str = "zoh") -> LTI:
    return LTI(
        impedance_system(),
        dt=dt,
        method=method,
        inputs={"F": 2},
        outputs={"xa": 2, "xa_dot": 2, "xa_ddot": 2},
    )


def lambda_system(lam: float = 15.0, Kv: float = 15.0, Kp: float = 30.0) -> control.StateSpace:
    """v = ((s + Kv)/(s + λ)) ė0 + (Kp/(s + λ)) e0 per axis, two axes; inputs (e0, ė0).

    Per axis: x' = −λ x + Kp e0 + (Kv − λ) ė0, v = x + ė0.
    """
    A = -lam * np.eye(2)
    B = np.hstack([Kp * np.eye(2), (Kv - lam) * np.eye(2)])
    C = np.eye(2)
    D = np.hstack([np.zeros((2, 2)), np.eye(2)])
    return control.ss(A, B, C, D)


def lambda_block(dt: float = 0.001, lam: float = 15.0, Kv: float = 20.0) -> LTI:
    return LTI(
        lambda_system(lam=lam, Kv=Kv), dt=dt, inputs={"e0": 2, "e0_dot": 2}, outputs={"v": 2}
    )
