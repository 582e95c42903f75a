"""Saturation: y = min(max(u, lower), upper), component-wise."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import components, count_members
from blocks.errors import ParameterError
from blocks.library.registry import register


@register("saturation")
class Saturation(Block):
    """Clips each component of u to [lower, upper].

    Parameters
    ----------
    lower
        Lower limit, scalar or one per component (may be ``Members``).
    upper
        Upper limit, scalar or one per component, not below ``lower`` (may be ``Members``).
    width
        Port width.
    """

    tunable_parameters = frozenset({"lower", "upper"})

    def __init__(self, lower: Any = -1.0, upper: Any = 1.0, width: int = 1) -> None:
        self.lower = lower
        self.upper = upper
        self.width = width
        self._lo = components(lower, width)
        self._hi = components(upper, width)
        if any(np.any(lo > hi) for lo, hi in zip(self._lo, self._hi, strict=True)):
            raise ParameterError(f"saturation: lower {lower!r} exceeds upper {upper!r}")
        super().__init__(inputs={"u": width}, outputs={"y": width})

    @property
    def members(self) -> int | None:
        return count_members(self.lower, self.upper)

    def output(self, t, state, inputs):
        return (
            tuple(
                ops.clip(u, lo, hi) for u, lo, hi in zip(inputs[0], self._lo, self._hi, strict=True)
            ),
        )
