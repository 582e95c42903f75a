"""The math a block's one definition is written with: one function for every kind of run.

A block's ``output`` and ``update`` are written once, with arithmetic operators
and these functions. Each function looks at what it is given and does the same
computation on it:

* Python floats (a single interpreted run): :mod:`math`;
* 1-D numpy arrays with one entry per member (a members run): numpy, elementwise;
* traced values (:class:`blocks.engine.trace.tracer.Traced`): the operation is
  recorded into the program of the tick, which the code generators turn into
  Python source and numba-compiled code.

Vectors and matrices are :class:`~blocks.engine.arrays.Array` values (``array``,
``concat``, ``shift``, ``matmul`` or ``@``, ``dot``, ``total``, ``search``, ``take``:
:mod:`blocks.engine.arrays`); the functions here apply to them element by element.

``where`` stands in for ``if``: a traced value has no truth value, so a branch on
a signal is written ``where(condition, if_true, if_false)`` and both branches are
computed. ``minimum``/``maximum`` are defined through ``where`` so that all three
kinds of run treat NaN the same way (as Python's ``min``/``max`` of two numbers do).
``any_true`` is the one data-dependent exit a block may take: it tells whether a
fault condition holds (for any member), and a traced run records it as a guard
that stops the run at that tick.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from blocks.engine.arrays import (
    SMALL,
    Array,
    any_of,
    array,
    concat,
    dot,
    elementwise,
    matmul,
    search,
    shift,
    take,
    total,
)
from blocks.engine.arrays import where as _array_where
from blocks.engine.trace.tracer import Traced, trace_call, trace_guard, trace_select


def floor_float(x: float) -> float:
    """C's ``floor`` of a Python float: ±0, ±inf and NaN kept, −0.0 kept (``math.floor``
    returns an int, which has no −0.0 and no infinity), so every engine gives the same bits."""
    if x == 0.0 or not math.isfinite(x):
        return x
    return float(math.floor(x))


def ceil_float(x: float) -> float:
    """C's ``ceil`` of a Python float: as :func:`floor_float`, and −0.0 for −1 < x < 0."""
    if x == 0.0 or not math.isfinite(x):
        return x
    up = float(math.ceil(x))
    return -0.0 if up == 0.0 and x < 0.0 else up


#: Functions of one argument: name -> (math version, numpy version).
UNARY = {
    "sin": (math.sin, np.sin),
    "cos": (math.cos, np.cos),
    "tan": (math.tan, np.tan),
    "asin": (math.asin, np.arcsin),
    "acos": (math.acos, np.arccos),
    "atan": (math.atan, np.arctan),
    "sinh": (math.sinh, np.sinh),
    "cosh": (math.cosh, np.cosh),
    "tanh": (math.tanh, np.tanh),
    "exp": (math.exp, np.exp),
    "log": (math.log, np.log),
    "log10": (math.log10, np.log10),
    "sqrt": (math.sqrt, np.sqrt),
    "fabs": (math.fabs, np.abs),
    "floor": (floor_float, np.floor),
    "ceil": (ceil_float, np.ceil),
}
#: Functions of two arguments.
BINARY = {
    "atan2": (math.atan2, np.arctan2),
    "hypot": (math.hypot, np.hypot),
}


def _unary(name: str) -> Any:
    scalar, vectorized = UNARY[name]

    def fn(x: Any) -> Any:
        if type(x) is float:  # the interpreted single run: the common case first
            return scalar(x)
        if isinstance(x, Traced):
            return trace_call(name, x)
        if isinstance(x, np.ndarray):
            return vectorized(x)
        if isinstance(x, Array):
            return elementwise(fn, x)
        return scalar(x)

    fn.__name__ = fn.__qualname__ = name
    fn.__doc__ = f"{name}(x) on a float, a members array, a traced value or an Array."
    return fn


def _binary(name: str) -> Any:
    scalar, vectorized = BINARY[name]

    def fn(a: Any, b: Any) -> Any:
        if isinstance(a, Array) or isinstance(b, Array):
            return elementwise(fn, a, b)
        if isinstance(a, Traced) or isinstance(b, Traced):
            return trace_call(name, a, b)
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return vectorized(a, b)
        return scalar(a, b)

    fn.__name__ = fn.__qualname__ = name
    fn.__doc__ = f"{name}(a, b) on floats, members arrays, traced values or Arrays."
    return fn


sin = _unary("sin")
cos = _unary("cos")
tan = _unary("tan")
asin = _unary("asin")
acos = _unary("acos")
atan = _unary("atan")
sinh = _unary("sinh")
cosh = _unary("cosh")
tanh = _unary("tanh")
exp = _unary("exp")
log = _unary("log")
log10 = _unary("log10")
sqrt = _unary("sqrt")
fabs = _unary("fabs")
floor = _unary("floor")
ceil = _unary("ceil")
atan2 = _binary("atan2")
hypot = _binary("hypot")


def where(condition: Any, if_true: Any, if_false: Any) -> Any:
    """``if_true`` where ``condition`` holds, else ``if_false``, component by component."""
    if any(isinstance(v, Array) for v in (condition, if_true, if_false)):
        return _array_where(condition, if_true, if_false)
    if isinstance(condition, Traced):
        return trace_select(condition, if_true, if_false)
    if isinstance(condition, np.ndarray):
        return np.where(condition, if_true, if_false)
    return if_true if condition else if_false


def minimum(a: Any, b: Any) -> Any:
    """The smaller of a and b (a when they are equal or b is NaN, as Python's ``min``)."""
    return where(b < a, b, a)


def maximum(a: Any, b: Any) -> Any:
    """The larger of a and b (a when they are equal or b is NaN, as Python's ``max``)."""
    return where(b > a, b, a)


def clip(x: Any, lower: Any, upper: Any) -> Any:
    """``min(max(x, lower), upper)``: x limited to [lower, upper]; NaN stays NaN."""
    return minimum(maximum(x, lower), upper)


def any_true(condition: Any) -> bool:
    """Whether a fault ``condition`` holds (for any member).

    In a traced run the condition is recorded as a guard of the block being
    traced and False is returned: the program goes on, and stops at the tick where
    the condition first holds, where the block is run again on its own to raise
    its own error.
    """
    if isinstance(condition, Array):
        condition = any_of(condition)
    if isinstance(condition, Traced):
        trace_guard(condition)
        return False
    if isinstance(condition, np.ndarray):
        return bool(np.any(condition))
    return bool(condition)


def is_traced(value: Any) -> bool:
    """Whether ``value`` is a traced value (the run is being turned into a program)."""
    return isinstance(value, Traced)


__all__ = [
    "BINARY",
    "SMALL",
    "UNARY",
    "Array",
    "acos",
    "any_true",
    "array",
    "asin",
    "atan",
    "atan2",
    "ceil",
    "clip",
    "concat",
    "cos",
    "cosh",
    "dot",
    "exp",
    "fabs",
    "floor",
    "hypot",
    "is_traced",
    "log",
    "log10",
    "matmul",
    "maximum",
    "minimum",
    "search",
    "shift",
    "sin",
    "sinh",
    "sqrt",
    "take",
    "tan",
    "tanh",
    "total",
    "where",
]
