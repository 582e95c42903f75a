"""Absolute value: y = |u|, component-wise."""

from __future__ import annotations

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.library.integrator import check_width
from blocks.library.registry import register


@register("abs")
class Abs(Block):
    """The absolute value, y = |u|, of each component (``fabs``: |−0.0| = 0.0, |NaN| is NaN).

    Parameters
    ----------
    width
        Width of u and y.

    Example: ``Abs(width=2)`` maps (−1.5, 2.0) to (1.5, 2.0).
    """

    def __init__(self, width: int = 1) -> None:
        self.width = check_width("abs", width)
        super().__init__(inputs={"u": width}, outputs={"y": width})

    def output(self, t, state, inputs):
        return (tuple(ops.fabs(u) for u in inputs[0]),)
