"""Backlash: play of a given width between the input and the output (gear lash)."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.errors import ParameterError
from blocks.library.checks import finite_vector, optional_period
from blocks.library.integrator import check_width
from blocks.library.registry import register


@register("backlash")
class Backlash(Block):
    """Backlash (Simulink's Backlash): y moves only while u pushes it at one end of the play.

    With h = deadband/2 and y[−1] = ``initial``, per component:

    * y[k] = u[k] − h if u[k] > y[k−1] + h (driven up),
    * y[k] = u[k] + h if u[k] < y[k−1] − h (driven down),
    * y[k] = y[k−1] otherwise (u inside the play).

    The state is y[k−1]; y depends on u directly. A NaN input holds y.

    Parameters
    ----------
    deadband
        Width of the play, in the units of u: non-negative, scalar or one per component
        (may be ``Members``); 0 makes y = u.
    initial
        The output before the first hit (units of u; may be ``Members``).
    dt
        Sample period, s; None runs at every base step.
    width
        Width of u and y.

    Example: ``Backlash(deadband=1.0)`` fed 0, 1, 2, 1.5, 1, 0 outputs 0, 0.5, 1.5, 1.5,
    1.5, 0.5.
    """

    def __init__(
        self, deadband: Any = 1.0, initial: Any = 0.0, dt: float | None = None, width: int = 1
    ) -> None:
        self.deadband = deadband
        self.initial = initial
        self.dt = dt
        self.width = width
        name = "backlash"
        n = check_width(name, width)
        band = finite_vector(name, "deadband", deadband, n)
        if any(np.any(b < 0.0) for b in band):
            raise ParameterError(f"{name}: deadband must be non-negative, got {deadband!r}")
        self._h = tuple(b / 2.0 for b in band)
        self._x0 = finite_vector(name, "initial", initial, n)
        super().__init__(inputs={"u": n}, outputs={"y": n}, sample_time=optional_period(name, dt))

    @property
    def members(self) -> int | None:
        return count_members(self.deadband, self.initial)

    def initial_state(self) -> tuple:
        return self._x0

    def output(self, t, state, inputs):
        parts = zip(inputs[0], state, self._h, strict=True)
        return (
            tuple(ops.where(u > x + h, u - h, ops.where(u < x - h, u + h, x)) for u, x, h in parts),
        )

    def update(self, t, state, inputs):
        (y,) = self.output(t, state, inputs)
        return tuple(y)
