"""Step source: y = initial before step_time, final from then on."""

from __future__ import annotations

from typing import Any

from blocks.engine.block import Block
from blocks.engine.emit import EmitContext, Emitted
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
        return (self._after if t >= self.step_time - 1e-9 else self._before,)

    def emit(self, ctx: EmitContext) -> Emitted:
        """The step as a conditional expression, inlined for the fused path."""
        threshold = ctx.literal(self.step_time - 1e-9)
        return Emitted(
            output=[
                f"{y} = {ctx.literal(a)} if t >= {threshold} else {ctx.literal(b)}"
                for y, a, b in zip(ctx.outputs["y"], self._after, self._before, strict=True)
            ]
        )
