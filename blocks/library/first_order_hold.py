"""First-order hold: samples u every dt and draws straight lines between (or beyond) samples."""

from __future__ import annotations

from typing import Any

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.errors import ParameterError
from blocks.library.checks import finite_vector
from blocks.library.integrator import check_period, check_width
from blocks.library.registry import register

METHODS = ("extrapolate", "interpolate")


@register("first_order_hold")
class FirstOrderHold(Block):
    """A first-order hold: samples u at t_k = k·dt and is piecewise linear in between.

    It runs at every base step (the fast rate) and samples u at the first step of each
    period dt (t_k = k·dt, to 1e-9 of a period). With τ = (t − t_k)/dt ∈ [0, 1) the
    fraction of the period since the last sample, per component:

    * ``extrapolate`` (the causal first-order hold, Simulink's First-Order Hold):
      y(t) = u[k] + (u[k] − u[k−1]) · τ, the line through the last two samples
      continued; y = u[k] at each sample, so y depends on u directly.
    * ``interpolate`` (the predictive, or triangle, hold delayed by one period):
      y(t) = u[k−1] + (u[k] − u[k−1]) · τ, the straight line from sample k−1 to sample
      k, drawn over the period after sample k: continuous, one period late, no direct
      feedthrough.

    Before the first sample u[−1] = ``initial``. The state is (u[k], u[k−1]) per
    component and k; dt should be a whole multiple of the base step (otherwise a
    sample is taken at the first step after each multiple of dt).

    Parameters
    ----------
    dt
        Sampling period of u, s.
    method
        ``extrapolate`` (default) or ``interpolate``.
    initial
        u[−1], the sample assumed before t = 0 (units of u; may be ``Members``).
    width
        Width of u and y.

    Example: ``FirstOrderHold(dt=0.1)`` on a run of 10 ms steps fed u = t² outputs 0 up to
    0.1 s, then 0.01 + 0.1·(t − 0.1) up to 0.2 s, then 0.04 + 0.3·(t − 0.2), ...
    """

    def __init__(
        self, dt: float = 0.1, method: str = "extrapolate", initial: Any = 0.0, width: int = 1
    ) -> None:
        self.dt = dt
        self.method = method
        self.initial = initial
        self.width = width
        name = "first_order_hold"
        n = check_width(name, width)
        self._dt = check_period(name, dt)
        if method not in METHODS:
            raise ParameterError(
                f"{name}: method must be extrapolate or interpolate, got {method!r}"
            )
        self._x0 = finite_vector(name, "initial", initial, n)
        feedthrough = method == "extrapolate"
        super().__init__(inputs={"u": n}, outputs={"y": n}, feedthrough=feedthrough)

    @property
    def members(self) -> int | None:
        return count_members(self.initial)

    def initial_state(self) -> tuple:
        # (u[k], u[k−1]) per component, then the index k of the last sample (none yet: −1).
        pairs = [c for x0 in self._x0 for c in (x0, x0)]
        return (*pairs, -1.0)

    def _sample(self, t, state):
        """The index of the current period, whether it is a new sample, and τ."""
        period = ops.floor(t / self._dt + 1e-9)
        return period, period > state[-1], (t - period * self._dt) / self._dt

    def output(self, t, state, inputs):
        _, new, tau = self._sample(t, state)
        values = []
        for j, u in enumerate(inputs[0]):
            last, before = state[2 * j], state[2 * j + 1]
            # At a new sample τ = 0: y is that sample (extrapolate) or the one before it.
            start = u if self.method == "extrapolate" else last
            if self.method == "extrapolate":
                line = last + (last - before) * tau
            else:
                line = before + (last - before) * tau
            values.append(ops.where(new, start, line))
        return (tuple(values),)

    def update(self, t, state, inputs):
        period, new, _ = self._sample(t, state)
        pairs = []
        for j, u in enumerate(inputs[0]):
            last, before = state[2 * j], state[2 * j + 1]
            pairs += [ops.where(new, u, last), ops.where(new, last, before)]
        return (*pairs, ops.where(new, period, state[-1]))
