"""The impedance filter of Figure 1: xa = (M s² + B s + K)⁻¹ F̃, as a python-control system."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine.members import Members
from blocks.errors import ParameterError
from blocks.library.lti import LTI, Matrices, continuous_when_zero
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


@register("impedance_filter")
class ImpedanceFilter(LTI):
    """The desired impedance, xa = (M s² + B s + K)⁻¹ F̃ (the paper's eq. 5), sampled or continuous.

    Input ``F_error`` F̃ = F − Fd (N), the force error; outputs ``xa`` (m),
    ``xa_dot`` (m/s) and ``xa_ddot`` = M⁻¹(F̃ − B ẋa − K xa) (m/s², which feeds
    F̃ through directly). The continuous system, kept as ``system`` (a
    ``control.StateSpace`` with states [xa, ẋa]), is sampled at ``dt`` with ``method``
    (zero-order hold by default: F̃ is held between samples); with ``dt`` 0 it is
    not sampled: the run's solver integrates it as written (a continuous ``lti``).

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
        Sample period, s; 0 for the continuous filter (Simulink's sample time 0).
    method
        Discretization: ``zoh``, ``foh`` or ``tustin``; with dt 0 nothing is discretized
        (the default ``zoh``, or ``continuous``).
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
        system = Matrices(A, Bin, C, D)
        lti_dt, lti_method = continuous_when_zero("impedance_filter", dt, method)
        super().__init__(
            system,
            dt=lti_dt,
            method=lti_method,
            inputs={"F_error": n},
            outputs={"xa": n, "xa_dot": n, "xa_ddot": n},
        )
        if self.continuous_time:  # the parameters as written (dt 0), for parameters()
            self.dt, self.method = dt, method
