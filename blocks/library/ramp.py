"""Ramp source: y = initial + slope · max(t − start_time, 0)."""

from __future__ import annotations

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.library.checks import finite_number
from blocks.library.integrator import check_width
from blocks.library.registry import register


@register("ramp")
class Ramp(Block):
    """A ramp (Simulink's Ramp): y = initial for t < start_time, then rises at ``slope``.

    In every component:

    y(t) = initial + slope · max(t − start_time, 0).

    Parameters
    ----------
    slope
        Rate of rise, (signal unit)/s.
    start_time
        Time the ramp starts, s.
    initial
        Output before the start, in the signal's unit.
    width
        Port width; every component carries the same ramp.

    Example: ``Ramp(slope=2.0, start_time=1.0, initial=0.5)`` is 0.5 up to 1 s and
    2.5 at 2 s.
    """

    def __init__(
        self, slope: float = 1.0, start_time: float = 0.0, initial: float = 0.0, width: int = 1
    ) -> None:
        name = "ramp"
        self.slope = finite_number(name, "slope", slope)
        self.start_time = finite_number(name, "start_time", start_time)
        self.initial = finite_number(name, "initial", initial)
        self.width = check_width(name, width)
        super().__init__(outputs={"y": width}, feedthrough=False)

    def output(self, t, state, inputs):
        value = self.initial + self.slope * ops.maximum(t - self.start_time, 0.0)
        return ((value,) * self.width,)
