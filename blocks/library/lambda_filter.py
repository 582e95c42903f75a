"""The λ filter of Figure 1, v = ((s + Kv)/(s + λ)) ė0 + (Kp/(s + λ)) e0 (python-control)."""

from __future__ import annotations

from typing import Any

import control
import numpy as np

from blocks.engine.backend import Backend
from blocks.errors import ParameterError
from blocks.library.impedance_filter import decoupled_axes, positive_definite
from blocks.library.lti import LTI
from blocks.library.registry import register


@register("lambda_filter")
class LambdaFilter(LTI):
    """The filtered error v of the adaptive loop (the paper's eq. 10), sampled at dt.

    v = ((s + Kv)/(s + λ)) ė0 + (Kp/(s + λ)) e0, so that v̇ + λ v = ë0 + Kv ė0 + Kp e0
    without measuring ë0. Realized as v = ė0 + w, ẇ = −λ w + Kp e0 + (Kv − λ I) ė0;
    ``system`` keeps that ``control.StateSpace`` (state w) and ``discrete_system``
    its zero-order-hold sampling. Inputs ``e0`` (m) and ``e0_dot`` (m/s); output
    ``v`` (m/s), which feeds ``e0_dot`` through directly.

    Parameters
    ----------
    Kp
        Position gain, 1/s²: a scalar (Kp·I) or a symmetric positive definite matrix.
    Kv
        Velocity gain, 1/s: scalar or symmetric positive definite matrix.
    lam
        λ, the filter's pole, 1/s (positive).
    width
        Number of Cartesian axes.
    dt
        Sample period, s.
    method
        Discretization: ``zoh``, ``foh`` or ``tustin``.
    """

    def __init__(
        self,
        Kp: Any = 30.0,
        Kv: Any = 15.0,
        lam: float = 15.0,
        width: int = 2,
        dt: float = 0.001,
        method: str = "zoh",
    ) -> None:
        if not (float(lam) > 0.0):
            raise ParameterError(f"lambda_filter: lam must be positive, got {lam!r}")
        self.Kp, self.Kv, self.lam, self.width = Kp, Kv, lam, width
        n = int(width)
        Kpm = positive_definite(Kp, n, "Kp", "lambda_filter")
        Kvm = positive_definite(Kv, n, "Kv", "lambda_filter")
        eye = np.eye(n)
        system = control.ss(
            -float(lam) * eye,
            np.hstack([Kpm, Kvm - float(lam) * eye]),
            eye,
            np.hstack([np.zeros((n, n)), eye]),
        )
        super().__init__(
            system, dt=dt, method=method, inputs={"e0": n, "e0_dot": n}, outputs={"v": n}
        )
        self._decoupled = all(np.count_nonzero(m - np.diag(np.diag(m))) == 0 for m in (Kpm, Kvm))

    def kernels(self, backend: Backend):
        if not self._decoupled or self.width != 2:
            return super().kernels(backend)
        A, B, C, D = self.discrete_matrices
        a1, a2 = float(A[0, 0]), float(A[1, 1])
        p1, p2, v1, v2 = float(B[0, 0]), float(B[1, 1]), float(B[0, 2]), float(B[1, 3])
        c1, c2, d1, d2 = float(C[0, 0]), float(C[1, 1]), float(D[0, 2]), float(D[1, 3])
        states, inputs = (0, 1), (0, 1, 0, 1)
        if not (
            decoupled_axes(A, states, states)
            and decoupled_axes(B, states, inputs)
            and decoupled_axes(C, states, states)
            and decoupled_axes(D, states, inputs)
            and not np.any(D[:, :2])
        ):  # e.g. a Tustin sampling feeds e0 through: the general kernel
            return super().kernels(backend)

        def output(t, state, inputs):
            w1, w2 = state
            ed1, ed2 = inputs[1]
            return ((c1 * w1 + d1 * ed1, c2 * w2 + d2 * ed2),)

        def update(t, state, inputs):
            w1, w2 = state
            (e1, e2), (ed1, ed2) = inputs
            return (a1 * w1 + p1 * e1 + v1 * ed1, a2 * w2 + p2 * e2 + v2 * ed2)

        return output, update
