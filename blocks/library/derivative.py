"""Continuous filtered derivative: y = s/(τ s + 1) u, integrated by the run's solver."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.errors import ParameterError
from blocks.library.integrator import check_width, vector
from blocks.library.registry import register


@register("derivative")
class Derivative(Block):
    """A filtered derivative, y = s/(τ s + 1) u ≈ du/dt, a continuous block.

    The ideal derivative s is not a system a solver can integrate (it is improper:
    its gain grows without bound with frequency, and a step of u would give an
    impulse), so the derivative is filtered by a first-order lag of time constant
    τ > 0: y follows du/dt for frequencies well below 1/τ and its gain stays below
    1/τ above. Per component, with z the lagged input (a continuous state):

        ż = (u − z)/τ,      y = (u − z)/τ

    so that Z = U/(τ s + 1) and Y = (U − Z)/τ = s/(τ s + 1) U. y depends on u
    directly (feedthrough). A small τ is a fast pole at −1/τ, which makes the
    diagram stiff for an explicit solver (its steps shrink to about τ): choose τ
    below the time scales of interest, not far below them.

    A ramp u = a t (z(0) = 0) gives y = a (1 − exp(−t/τ)); u = sin(ω t) gives,
    once the transient exp(−t/τ) has died out, y = ω/(1 + (ωτ)²) (cos ωt + ωτ sin ωt).

    Parameters
    ----------
    tau
        Filter time constant τ, s: positive and finite, scalar or one per component
        (may be ``Members``).
    initial
        z(0), the input the filter assumes before t = 0 (units of u): scalar or one per
        component (may be ``Members``). With z(0) = u(0) the output starts at 0; the
        default 0 makes an input that starts away from 0 a jump, y(0) = u(0)/τ.
    width
        Width of u and y.
    """

    def __init__(self, tau: Any = 0.01, initial: Any = 0.0, width: int = 1) -> None:
        self.tau = tau
        self.initial = initial
        self.width = width
        name = "derivative"
        n = check_width(name, width)
        taus = vector(name, "tau", tau, n)
        if not all(np.all(np.isfinite(t)) and np.all(t > 0.0) for t in taus):
            raise ParameterError(
                f"{name}: tau must be a positive, finite time constant in s, got {tau!r} "
                "(the unfiltered derivative s cannot be integrated: it is improper)"
            )
        self._rate = tuple(1.0 / t for t in taus)  # 1/τ, 1/s
        self._z0 = vector(name, "initial", initial, n)
        if not all(np.all(np.isfinite(z)) for z in self._z0):
            raise ParameterError(f"{name}: initial must be finite, got {initial!r}")
        super().__init__(inputs={"u": n}, outputs={"y": n}, feedthrough=True, continuous_states=n)

    @property
    def members(self) -> int | None:
        return count_members(self.tau, self.initial)

    def initial_state(self) -> tuple:
        return self._z0

    def output(self, t, state, inputs):
        return (tuple((u - z) * r for u, z, r in zip(inputs[0], state, self._rate, strict=True)),)

    def derivatives(self, t, state, inputs):
        """ż = (u − z)/τ: the lagged input follows u (units of u per s); equal to y."""
        (y,) = self.output(t, state, inputs)
        return y


__all__ = ["Derivative"]
