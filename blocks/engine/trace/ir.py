"""The program of a tick: straight-line SSA over float64 and bool values.

A :class:`Program` is a list of :class:`Node` in the order they were recorded;
a node's arguments are indices of earlier nodes, so the list is already in an
order that can be computed top to bottom. Leaves are the time ``t``, a
component of a block's state, a component of a held signal (its value from the
previous hit), or a constant. Constants are kept apart from the structure: the
generators name them by position in a table passed in as an argument, so two
runs that differ in parameter values generate the same source and share one
compiled program.

Every operation is one IEEE double operation (or a libm call) in the order the
block wrote it; nothing is reassociated, so a generated program computes the
same bits as the block's own Python on floats.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Binary arithmetic ops (float, float -> float).
ARITHMETIC = ("add", "sub", "mul", "div", "pow", "mod", "floordiv")
#: Comparisons (float, float -> bool).
COMPARISONS = ("lt", "le", "gt", "ge", "eq", "ne")
#: Logic (bool, bool -> bool), and not (bool -> bool).
LOGIC = ("and", "or")


@dataclass(frozen=True, slots=True)
class Node:
    """One value of the program.

    ``op`` is a leaf kind (``const``, ``time``, ``state``, ``held``, ``arg``, ``opaque``),
    an arithmetic op, a comparison, ``and``/``or``/``not``, ``neg``, ``b2f`` (a
    bool as 0.0 or 1.0), ``select`` (condition, if true, if false) or ``call``
    (a function of :mod:`blocks.engine.ops` named by ``attr``). ``dtype`` is
    ``"f"`` (float64) or ``"b"`` (bool).
    """

    op: str
    args: tuple[int, ...]
    attr: Any
    dtype: str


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


def is_member_constant(value: Any) -> bool:
    """Whether a constant holds one value per member (an array) rather than one for all."""
    return isinstance(value, np.ndarray)
