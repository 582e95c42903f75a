"""Step source: y = initial before step_time, final from then on."""

from __future__ import annotations

import math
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

    At ticks a step time within a nanosecond after a tick lands on that tick (the tick's
    time k·base_step may round below a step time meant to be on it). For continuous
    blocks it feeds, the step is a time event: the solver ends a step exactly at
    ``step_time`` and sees ``initial`` before it, ``final`` from it on.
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

    @property
    def has_time_events(self) -> bool:
        return True

    def next_time_event(self, t: float) -> float:
        """``step_time`` while it is ahead of ``t`` (s), then none."""
        return float(self.step_time) if self.step_time > t else math.inf
