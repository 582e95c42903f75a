"""The program of a tick: straight-line SSA over float64, bool and index values and arrays of them.

A :class:`Program` is a list of :class:`Node` in the order they were recorded;
a node's arguments are indices of earlier nodes, so the list is already in an
order that can be computed top to bottom. Leaves are the time ``t``, a
component of a block's state (or the whole state of a block that keeps it as
an array), a component of a held signal (its value from the previous hit), or
a constant. Constants are kept apart from the structure: the generators name
them by position in a table passed in as an argument, so two runs that differ
in parameter values generate the same source and share one compiled program.

A node has a shape: ``()`` for a scalar, the common case, or the shape of a
vector or matrix (:data:`ARRAY_OPS`). An array is one node however many
elements it has, and the generators emit it as a loop, so the size of the
generated code follows the program, not the data (a table of 100,000
breakpoints is one constant and one ``search``).

Every operation is one IEEE double operation (or a libm call) in the order the
block wrote it; nothing is reassociated, so a generated program computes the
same bits as the block's own Python on floats. An array operation is the
element-by-element scalar code it stands for: an element-wise op applies the
scalar op to each element, a matrix product sums its products left to right
from the first (``a0*b0 + a1*b1 + ...``, no fused multiply-add), a ``sum``
likewise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Binary arithmetic ops (float, float -> float).
ARITHMETIC = ("add", "sub", "mul", "div", "pow", "mod", "floordiv")
#: Comparisons (float, float -> bool).
COMPARISONS = ("lt", "le", "gt", "ge", "eq", "ne")
#: Logic (bool, bool -> bool), and not (bool -> bool).
LOGIC = ("and", "or")

#: The ops that only arrays have (element-wise ops are the scalar ops on array nodes):
#:
#: ``item``       a[attr]: one element (attr its flat, row-major index) as a scalar;
#: ``view``       elements a[offset + stride·e] for e in range(size) (attr (offset, stride)):
#:                a slice, a row or a column, or a reshape (offset 0, stride 1), of shape ``shape``;
#: ``concat``     the elements of the arguments (scalars and arrays) end to end, a vector;
#: ``transpose``  a matrix's transpose;
#: ``matmul``     a @ b of a vector or matrix with a vector or matrix, each entry summed left to
#:                right over the inner index;
#: ``sum``        (a,): a[0] + a[1] + ..., or (s, a): s + a[0] + a[1] + ..., left to right;
#: ``search``     (b, x): the segment of x in the increasing vector b, an index: the first j in
#:                1 .. n−1 with x < b[j], less one, or n − 1 when there is none (x ≥ b[n−1], NaN);
#: ``take``       (a, i[, j]): a[i + attr[0]] of a vector, a[i + attr[0], j + attr[1]] of a matrix,
#:                for index values i, j (``search`` results).
ARRAY_OPS = ("item", "view", "concat", "transpose", "matmul", "sum", "search", "take")


@dataclass(frozen=True, slots=True)
class Node:
    """One value of the program.

    ``op`` is a leaf kind (``const``, ``time``, ``state``, ``held``, ``arg``, ``opaque``),
    an arithmetic op, a comparison, ``and``/``or``/``not``, ``neg``, ``b2f`` (a
    bool as 0.0 or 1.0), ``select`` (condition, if true, if false) or ``call``
    (a function of :mod:`blocks.engine.ops` named by ``attr``), and on arrays
    those element by element and :data:`ARRAY_OPS`. ``dtype`` is ``"f"``
    (float64), ``"b"`` (bool) or ``"i"`` (an index into an array, from ``search``).
    A ``state`` leaf of an array is the whole state of a block (``attr`` its first
    flat index); a ``const`` of shape s holds an array of shape s, or of shape
    (members, *s) for one value per member.
    """

    op: str
    args: tuple[int, ...]
    attr: Any
    dtype: str
    #: ``()`` for a scalar; the shape of an array (its elements are stored row-major).
    shape: tuple[int, ...] = ()

    @property
    def size(self) -> int:
        """How many elements the node has (1 for a scalar)."""
        return math.prod(self.shape)


@dataclass
class Guard:
    """A condition that stops the run at the tick where it holds.

    ``kind`` is ``"block"`` (the block asked with ``ops.any_true``) or ``"divide"``
    (a division by zero, which Python raises and compiled code would not).
    """

    node: int
    block: int
    stage: str
    kind: str


@dataclass
class Program:
    """The recorded nodes, their constants and guards, and what each node belongs to.

    ``block_of[i]`` and ``stage_of[i]`` say which block (index in the diagram) and
    which stage (``output``/``update``) first recorded node i.
    """

    nodes: list[Node] = field(default_factory=list)
    guards: list[Guard] = field(default_factory=list)
    block_of: list[int] = field(default_factory=list)
    stage_of: list[str] = field(default_factory=list)


def row_major_strides(shape: tuple[int, ...]) -> list[int]:
    """How many elements apart neighbours along each axis are, in row-major order."""
    out, step = [], 1
    for n in reversed(shape):
        out.append(step)
        step *= n
    return out[::-1]


def is_member_constant(value: Any, shape: tuple[int, ...] = ()) -> bool:
    """Whether a constant of this ``shape`` holds one value per member rather than one for all.

    A per-member constant has a leading member axis: shape (members, *shape).
    """
    return isinstance(value, np.ndarray) and value.ndim == len(shape) + 1
