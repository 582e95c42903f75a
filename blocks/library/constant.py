"""Constant source: y = value."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine.block import Block, Port
from blocks.engine.members import Members, components, count_members
from blocks.library.registry import register


@register("constant")
class Constant(Block):
    """A constant signal, y = value.

    Parameters
    ----------
    value
        The value: a scalar or a vector (its length is the port width); may be
        ``Members`` for one value per member.
    unit
        Unit of the signal, for plots and exports.

    Example: ``Constant([0.0, 9.81])`` has one output ``y`` of width 2.
    """

    tunable_parameters = frozenset({"value"})

    def __init__(self, value: Any = 0.0, unit: str = "") -> None:
        self.value = value
        self.unit = unit
        sample = value.values[0] if isinstance(value, Members) else value
        width = int(np.size(sample))
        self._y = components(value, width)
        super().__init__(outputs=[Port("y", width, unit)], feedthrough=False)

    @property
    def members(self) -> int | None:
        return count_members(self.value)

    def output(self, t, state, inputs):
        return (self._y,)
