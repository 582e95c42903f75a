"""The impedance filter of Figure 1: xa = (M s² + B s + K)⁻¹ F̃, as a python-control system."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import control
import numpy as np

from blocks.engine.backend import Backend
from blocks.engine.members import Members
from blocks.errors import ParameterError
from blocks.library.lti import LTI
from blocks.library.registry import register

FORCE_SIGNS = ("on_robot", "literal")


def positive_definite(value: Any, width: int, name: str, where: str) -> np.ndarray:
    """``value`` (a scalar s meaning s·I, or a width×width matrix) as a symmetric PD matrix."""
    if isinstance(value, Members):
        raise ParameterError(
            f"{where}: {name} must be one value for all members (a python-control system "
            "has one set of matrices)"
        )
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(width)
    if arr.shape != (width, width):
        raise ParameterError(
            f"{where}: {name} must be a scalar or a {width}x{width} matrix, got shape {arr.shape}"
        )
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise ParameterError(f"{where}: {name} must be symmetric, got {arr.tolist()}")
    if not np.all(np.isfinite(arr)) or np.min(np.linalg.eigvalsh(arr)) <= 0.0:
        raise ParameterError(f"{where}: {name} must be positive definite, got {arr.tolist()}")
    return arr


def decoupled_axes(matrix: np.ndarray, row_axes: Sequence[int], col_axes: Sequence[int]) -> bool:
    """Whether ``matrix`` couples no row with a column of another axis (zeros off the axes)."""
    return all(
        matrix[i, j] == 0.0
        for i, ri in enumerate(row_axes)
        for j, cj in enumerate(col_axes)
        if ri != cj
    )


@register("impedance_filter")
class ImpedanceFilter(LTI):
    """The desired impedance, xa = (M s² + B s + K)⁻¹ F̃ (the paper's eq. 5), sampled at dt.

    Input ``F_error`` F̃ = F − Fd (N), the force error; outputs ``xa`` (m),
    ``xa_dot`` (m/s) and ``xa_ddot`` = M⁻¹(F̃ − B ẋa − K xa) (m/s², which feeds
    F̃ through directly). The continuous system, kept as ``system`` (a
    ``control.StateSpace`` with states [xa, ẋa]), is sampled with ``method``
    (zero-order hold by default: F̃ is held between samples).

    Parameters
    ----------
    M
        Desired inertia, kg: a scalar (M·I) or a symmetric positive definite matrix.
    B
        Desired damping, N·s/m: scalar or symmetric positive definite matrix.
    K
        Desired stiffness, N/m: scalar or symmetric positive definite matrix.
    width
        Number of Cartesian axes.
    dt
        Sample period, s.
    method
        Discretization: ``zoh``, ``foh`` or ``tustin``.
    force_sign
        ``on_robot`` (default): F̃ is the force the environment exerts on the
        robot, so the arm complies. ``literal``: the filter is driven by −F̃,
        the paper's literal sign (the force the robot exerts on the wall, for
        Fd = 0); at a stiff wall this makes the loop anti-compliant and unstable.
    """

    def __init__(
        self,
        M: Any = 1.0,
        B: Any = 10.0,
        K: Any = 25.0,
        width: int = 2,
        dt: float = 0.001,
        method: str = "zoh",
        force_sign: str = "on_robot",
    ) -> None:
        if force_sign not in FORCE_SIGNS:
            raise ParameterError(
                f"impedance_filter: force_sign must be one of {', '.join(FORCE_SIGNS)}, "
                f"got {force_sign!r}"
            )
        self.M, self.B, self.K, self.width, self.force_sign = M, B, K, width, force_sign
        n = int(width)
        Mm, Bm, Km = (
            positive_definite(v, n, k, "impedance_filter")
            for k, v in (("M", M), ("B", B), ("K", K))
        )
        Minv = np.linalg.inv(Mm)
        sign = 1.0 if force_sign == "on_robot" else -1.0
        eye, zero = np.eye(n), np.zeros((n, n))
        A = np.block([[zero, eye], [-Minv @ Km, -Minv @ Bm]])
        Bin = np.vstack([zero, sign * Minv])
        C = np.vstack([np.hstack([eye, zero]), np.hstack([zero, eye]), A[n:]])
        D = np.vstack([zero, zero, sign * Minv])
        system = control.ss(A, Bin, C, D)
        super().__init__(
            system,
            dt=dt,
            method=method,
            inputs={"F_error": n},
            outputs={"xa": n, "xa_dot": n, "xa_ddot": n},
        )
        self._decoupled = all(np.count_nonzero(m - np.diag(np.diag(m))) == 0 for m in (Mm, Bm, Km))

    def kernels(self, backend: Backend):
        if not self._decoupled or self.width != 2:
            return super().kernels(backend)
        # Two independent axes: states (xa1, xa2, ẋa1, ẋa2), each axis a 2-state filter.
        A, Bd, C, D = self.discrete_matrices
        a11, a12, a13, a14 = (float(A[0, 0]), float(A[0, 2]), float(A[2, 0]), float(A[2, 2]))
        b11, b13 = float(Bd[0, 0]), float(Bd[2, 0])
        a21, a22, a23, a24 = (float(A[1, 1]), float(A[1, 3]), float(A[3, 1]), float(A[3, 3]))
        b21, b23 = float(Bd[1, 1]), float(Bd[3, 1])
        c1x, c1v, d1 = float(C[4, 0]), float(C[4, 2]), float(D[4, 0])
        c2x, c2v, d2 = float(C[5, 1]), float(C[5, 3]), float(D[5, 1])
        states, inputs, outputs = (0, 1, 0, 1), (0, 1), (0, 1, 0, 1, 0, 1)
        if not (
            decoupled_axes(A, states, states)
            and decoupled_axes(Bd, states, inputs)
            and decoupled_axes(C, outputs, states)
            and decoupled_axes(D, outputs, inputs)
            and np.array_equal(C[:4], np.eye(4))
            and not np.any(D[:4])
        ):  # e.g. a Tustin sampling feeds F̃ through to every output: the general kernel
            return super().kernels(backend)

        def output(t, state, inputs):
            x1, x2, v1, v2 = state
            u1, u2 = inputs[0]
            return (
                (x1, x2),
                (v1, v2),
                (c1x * x1 + c1v * v1 + d1 * u1, c2x * x2 + c2v * v2 + d2 * u2),
            )

        def update(t, state, inputs):
            x1, x2, v1, v2 = state
            u1, u2 = inputs[0]
            return (
                a11 * x1 + a12 * v1 + b11 * u1,
                a21 * x2 + a22 * v2 + b21 * u2,
                a13 * x1 + a14 * v1 + b13 * u1,
                a23 * x2 + a24 * v2 + b23 * u2,
            )

        return output, update
