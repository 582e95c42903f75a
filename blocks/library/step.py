"""Step source: y = initial before step_time, final from then on."""

from __future__ import annotations

from typing import Any

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import components
from blocks.library.registry import register


@register("step")
class Step(Block):
    """A step: y = initial for t < step_time, y = final for t >= step_time.

    Parameters
    ----------
    step_time
        Time of the step, s.
    initial
        Value before the step (scalar or vector).
    final
        Value from the step on (scalar or vector).
    width
        Port width; scalars broadcast to it.
    """

    def __init__(
        self, step_time: float = 0.0, initial: Any = 0.0, final: Any = 1.0, width: int = 1
    ) -> None:
        self.step_time = step_time
        self.initial = initial
        self.final = final
        self.width = width
        self._before = components(initial, width)
        self._after = components(final, width)
        super().__init__(outputs={"y": width}, feedthrough=False)

    def output(self, t, state, inputs):
        # A tolerance of a nanosecond makes a step at a tick time land on that tick.
        after = t >= self.step_time - 1e-9
        return (
            tuple(ops.where(after, a, b) for a, b in zip(self._after, self._before, strict=True)),
        )
