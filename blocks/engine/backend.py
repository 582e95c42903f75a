"""Backends: what a signal component is in a run, and the math that works on it.

A single run carries each component of a signal as a Python float; that is the
fastest representation the interpreter has (a 2-vector as a numpy array costs
about 20 times more per operation). A members run carries each component as a
1-D numpy array with one entry per member, so that N parameter sets advance in
one pass of the scheduler. Blocks written with arithmetic operators and the
backend's functions (``backend.sin``, ``backend.where``, ...) serve both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Backend:
    """The numeric vocabulary of one kind of run.

    ``members`` is None for a single run (components are floats) and the number
    of members otherwise (components are arrays of that length).
    """

    name: str
    members: int | None
    sin: Any
    cos: Any
    tan: Any
    exp: Any
    log: Any
    sqrt: Any
    atan2: Any
    fabs: Any

    def where(self, condition: Any, if_true: Any, if_false: Any) -> Any:
        """``if_true`` where ``condition`` holds, else ``if_false``, component-wise."""
        if self.members is None:
            return if_true if condition else if_false
        return np.where(condition, if_true, if_false)

    def any_true(self, condition: Any) -> bool:
        """Whether ``condition`` holds for any member."""
        if self.members is None:
            return bool(condition)
        return bool(np.any(condition))

    def all_finite(self, value: Any) -> bool:
        """Whether ``value`` (a component, or a sum of components) is finite for every member."""
        if self.members is None:
            return math.isfinite(value)
        return bool(np.all(np.isfinite(value)))

    def constant(self, value: float) -> Any:
        """A component that holds ``value`` for every member."""
        if self.members is None:
            return float(value)
        return np.full(self.members, float(value))


#: The math functions every backend offers, under the names of Python's ``math`` module.
FUNCTIONS = ("sin", "cos", "tan", "exp", "log", "sqrt", "atan2", "fabs")
_NUMPY_NAMES = {"atan2": "arctan2", "fabs": "abs"}

SCALAR = Backend("scalar", None, **{f: getattr(math, f) for f in FUNCTIONS})


def member_backend(members: int) -> Backend:
    """The backend of a run with ``members`` parameter sets."""
    if members < 1:
        raise ValueError(f"a members run needs at least one member, got {members}")
    functions = {f: getattr(np, _NUMPY_NAMES.get(f, f)) for f in FUNCTIONS}
    return Backend("members", members, **functions)
