"""Selector: y = (u[i0], u[i1], ...), components of u picked by index."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from blocks.engine.block import Block
from blocks.errors import ParameterError
from blocks.library.integrator import check_width
from blocks.library.registry import register


@register("selector")
class Selector(Block):
    """Picks components of u by index: y_j = u[indices[j]], indices counted from 0.

    An index may repeat (a component copied twice) and the order is free (a
    permutation). The indices are fixed: they shape the routing, not a signal.

    Parameters
    ----------
    indices
        The components of u to pass on, in order: whole numbers from 0 to width − 1
        (0-based, as in Python; Simulink counts from 1). y has one component per index.
    width
        Width of u.

    Example: ``Selector([2, 0], width=3)`` maps (a, b, c) to (c, a).
    """

    def __init__(self, indices: Sequence[int] = (0,), width: int = 1) -> None:
        name = "selector"
        self.width = check_width(name, width)
        try:
            picked = list(indices)
        except TypeError:
            raise ParameterError(f"{name}: indices must be a list of whole numbers") from None
        if not picked:
            raise ParameterError(f"{name}: indices must name at least one component")
        for i in picked:
            if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
                raise ParameterError(f"{name}: indices must be whole numbers, got {i!r}")
            if not 0 <= i < width:
                raise ParameterError(
                    f"{name}: index {i} is outside u's components 0 to {width - 1}"
                )
        self.indices = [int(i) for i in picked]
        super().__init__(inputs={"u": width}, outputs={"y": len(picked)})

    def output(self, t, state, inputs):
        u = inputs[0]
        return (tuple(u[i] for i in self.indices),)
