"""The λ filter of Figure 1, v = ((s + Kv)/(s + λ)) ė0 + (Kp/(s + λ)) e0 (python-control)."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.errors import ParameterError
from blocks.library.impedance_filter import positive_definite
from blocks.library.lti import LTI, Matrices, continuous_when_zero
from blocks.library.registry import register


@register("lambda_filter")
class LambdaFilter(LTI):
    """The filtered error v of the adaptive loop (the paper's eq. 10), sampled or continuous.

    v = ((s + Kv)/(s + λ)) ė0 + (Kp/(s + λ)) e0, so that v̇ + λ v = ë0 + Kv ė0 + Kp e0
    without measuring ë0. Realized as v = ė0 + w, ẇ = −λ w + Kp e0 + (Kv − λ I) ė0;
    ``system`` keeps that ``control.StateSpace`` (state w) and ``discrete_system``
    its zero-order-hold sampling at ``dt``; with ``dt`` 0 it is not sampled, the run's
    solver integrates w (a continuous ``lti``). Inputs ``e0`` (m) and ``e0_dot`` (m/s);
    output ``v`` (m/s), which feeds ``e0_dot`` through directly.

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
        Sample period, s; 0 for the continuous filter (Simulink's sample time 0).
    method
        Discretization: ``zoh``, ``foh`` or ``tustin``; with dt 0 nothing is discretized
        (the default ``zoh``, or ``continuous``).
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
        system = Matrices(
            -float(lam) * eye,
            np.hstack([Kpm, Kvm - float(lam) * eye]),
            eye,
            np.hstack([np.zeros((n, n)), eye]),
        )
        lti_dt, lti_method = continuous_when_zero("lambda_filter", dt, method)
        super().__init__(
            system,
            dt=lti_dt,
            method=lti_method,
            inputs={"e0": n, "e0_dot": n},
            outputs={"v": n},
        )
        if self.continuous_time:  # the parameters as written (dt 0), for parameters()
            self.dt, self.method = dt, method
