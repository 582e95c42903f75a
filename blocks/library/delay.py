"""Unit delay: y[k] = u[k-1]."""

from __future__ import annotations

from typing import Any

from blocks.engine.block import Block
from blocks.engine.members import Members, components, count_members
from blocks.library.registry import register


@register("unit_delay")
class UnitDelay(Block):
    """Delays its input by one sample: y at a hit is u at the previous hit.

    It has no direct feedthrough, so it breaks algebraic loops.

    Parameters
    ----------
    width
        Port width.
    initial
        Output at the first hit (scalar or vector; may be ``Members``).
    dt
        Sample period, s; None delays by one base step.
    """

    def __init__(self, width: int = 1, initial: Any = 0.0, dt: float | None = None) -> None:
        self.width = width
        self.initial = initial
        self.dt = dt
        self._x0 = components(initial, width)
        super().__init__(
            inputs={"u": width}, outputs={"y": width}, feedthrough=False, sample_time=dt
        )

    @property
    def members(self) -> int | None:
        return count_members(self.initial) if isinstance(self.initial, Members) else None

    def initial_state(self) -> tuple:
        return self._x0

    def output(self, t, state, inputs):
        return (state,)

    def update(self, t, state, inputs):
        return tuple(inputs[0])
