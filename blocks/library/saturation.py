"""Saturation: y = min(max(u, lower), upper), component-wise."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine.backend import Backend
from blocks.engine.block import Block
from blocks.engine.emit import EmitContext, Emitted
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
                min(max(u, lo), hi) for u, lo, hi in zip(inputs[0], self._lo, self._hi, strict=True)
            ),
        )

    def kernels(self, backend: Backend):
        if backend.members is None:
            return self.output, self.update
        lo, hi = self._lo, self._hi

        def clip(t, state, inputs):
            return (tuple(np.clip(u, a, b) for u, a, b in zip(inputs[0], lo, hi, strict=True)),)

        return clip, self.update

    def emit(self, ctx: EmitContext) -> Emitted | None:
        """min(max(u, lower), upper) per component, inlined for the fused path."""
        if self.members is not None:
            return None
        return Emitted(
            output=[
                f"{y} = min(max({u}, {ctx.literal(lo)}), {ctx.literal(hi)})"
                for y, u, lo, hi in zip(
                    ctx.outputs["y"], ctx.inputs["u"], self._lo, self._hi, strict=True
                )
            ]
        )
