"""Rate limiter: the output follows the input at a bounded rising and falling slew rate."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.errors import ParameterError
from blocks.library.checks import finite_vector
from blocks.library.integrator import check_period, check_width, vector
from blocks.library.registry import register


@register("rate_limiter")
class RateLimiter(Block):
    """Limits the change of y per sample: y[k] = clip(u[k], y[k−1] + F·dt, y[k−1] + R·dt).

    R (``rising``, ≥ 0) and F (``falling``, ≤ 0, Simulink's sign) are slew rates in units
    of u per second; per hit y rises by at most R·dt and falls by at most |F|·dt, and
    equals u exactly where u is within reach. y[−1] = ``initial``: the first hit already
    limits, y[0] = clip(u[0], initial + F·dt, initial + R·dt). The state is y[k−1]; y
    depends on u directly. An infinite rate does not limit that direction.

    Parameters
    ----------
    rising
        Rising slew rate R, (units of u)/s: non-negative, may be inf; scalar or one per
        component (may be ``Members``).
    falling
        Falling slew rate F, (units of u)/s: non-positive, may be −inf (may be ``Members``).
    dt
        Sample period, s.
    initial
        The output before the first hit, y[−1] (units of u; may be ``Members``).
    width
        Width of u and y.

    Example: ``RateLimiter(rising=2.0, falling=-1.0, dt=0.1)`` fed a unit step from 0
    outputs 0.2, 0.4, ..., 1.0 (five hits); stepping back to 0 it falls 0.1 per hit.
    """

    def __init__(
        self,
        rising: Any = 1.0,
        falling: Any = -1.0,
        dt: float = 0.01,
        initial: Any = 0.0,
        width: int = 1,
    ) -> None:
        self.rising = rising
        self.falling = falling
        self.dt = dt
        self.initial = initial
        self.width = width
        name = "rate_limiter"
        n = check_width(name, width)
        period = check_period(name, dt)
        up = vector(name, "rising", rising, n)
        down = vector(name, "falling", falling, n)
        if any(np.any(r < 0.0) for r in up):
            raise ParameterError(f"{name}: rising must be non-negative, got {rising!r}")
        if any(np.any(f > 0.0) for f in down):
            raise ParameterError(
                f"{name}: falling must be non-positive (a rate of fall), got {falling!r}"
            )
        self._x0 = finite_vector(name, "initial", initial, n)
        self._up = tuple(r * period for r in up)  # an infinite rate stays infinite
        self._down = tuple(f * period for f in down)
        super().__init__(inputs={"u": n}, outputs={"y": n}, sample_time=period)

    @property
    def members(self) -> int | None:
        return count_members(self.rising, self.falling, self.initial)

    def initial_state(self) -> tuple:
        return self._x0

    def output(self, t, state, inputs):
        parts = zip(inputs[0], state, self._down, self._up, strict=True)
        return (tuple(ops.clip(u, x + lo, x + hi) for u, x, lo, hi in parts),)

    def update(self, t, state, inputs):
        (y,) = self.output(t, state, inputs)
        return tuple(y)
