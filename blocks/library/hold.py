"""Zero-order hold: samples its input at its own rate and holds it."""

from __future__ import annotations

from blocks.engine.block import Block
from blocks.library.registry import register


@register("zero_order_hold")
class ZeroOrderHold(Block):
    """Samples u at every hit of its period and holds the value until the next hit.

    This is the rate transition from a fast block to a slow one (or the
    reverse): the output changes only at the hold's own hits.

    Parameters
    ----------
    dt
        Sample period, s.
    width
        Port width.
    offset
        Time of the first hit, s (a whole multiple of the base step, below dt).
    """

    def __init__(self, dt: float, width: int = 1, offset: float = 0.0) -> None:
        from blocks.engine.block import SampleTime

        self.dt = dt
        self.width = width
        self.offset = offset
        super().__init__(
            inputs={"u": width}, outputs={"y": width}, sample_time=SampleTime(dt, offset)
        )

    def output(self, t, state, inputs):
        return (tuple(inputs[0]),)
