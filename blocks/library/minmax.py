"""Minimum and maximum: element-wise of several inputs, or over the components of one."""

from __future__ import annotations

from functools import reduce

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.library.checks import check_count
from blocks.library.integrator import check_width
from blocks.library.registry import register

#: The most inputs a min/max block takes.
MAX_INPUTS = 64


class _Extremum(Block):
    """The common part of ``min`` and ``max``: ports from ``count`` and ``width``."""

    _pick = staticmethod(ops.minimum)

    def __init__(self, count: int = 2, width: int = 1) -> None:
        name = self.type_name
        self.count = check_count(name, "count", count, 1, MAX_INPUTS)
        self.width = check_width(name, width)
        if count == 1:
            super().__init__(inputs={"u": width}, outputs={"y": 1})
        else:
            super().__init__(
                inputs={f"u{i + 1}": width for i in range(count)}, outputs={"y": width}
            )

    def output(self, t, state, inputs):
        if self.count == 1:  # over the components of u, left to right
            return ((reduce(self._pick, inputs[0]),),)
        columns = zip(*inputs, strict=True)  # component j of u1, u2, ...
        return (tuple(reduce(self._pick, column) for column in columns),)


@register("min")
class Min(_Extremum):
    """The smallest value: y_j = min(u1_j, u2_j, ...) element-wise, or y = min_j u_j of one input.

    With ``count`` ≥ 2 the inputs u1 ... u<count> are equally wide and y has their width;
    with ``count: 1`` the one input u (of ``width`` components) gives y of width 1, its
    smallest component. Taken left to right with min(a, b) = b if b < a else a (Python's
    ``min``): a NaN is passed on when it comes first and skipped when it comes later.

    Parameters
    ----------
    count
        Number of inputs, 1 to 64; 1 takes the minimum over the components of u.
    width
        Width of every input (and of y when ``count`` ≥ 2).

    Example: ``Min()`` maps u1 = 3, u2 = −1 to −1; ``Min(count=1, width=3)`` maps
    (2, −4, 1) to −4.
    """

    _pick = staticmethod(ops.minimum)


@register("max")
class Max(_Extremum):
    """The largest value: y_j = max(u1_j, u2_j, ...) element-wise, or y = max_j u_j of one input.

    As ``min``, with max(a, b) = b if b > a else a (Python's ``max``).

    Parameters
    ----------
    count
        Number of inputs, 1 to 64; 1 takes the maximum over the components of u.
    width
        Width of every input (and of y when ``count`` ≥ 2).

    Example: ``Max(count=3)`` maps u1 = 3, u2 = −1, u3 = 5 to 5.
    """

    _pick = staticmethod(ops.maximum)
