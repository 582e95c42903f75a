"""The value of an expression tree, computed with :mod:`blocks.engine.ops`.

A block that computes a user's expression (the trajectory) evaluates the
validated tree with this one function, so the same arithmetic runs on Python
floats, on members arrays and on traced values (which is how expressions reach
generated and compiled code without any text of the diagram file). Numbers
fold as Python computes them; squares are products (as the expression compiler
computes them); ``a if c else b`` is lazy when c is a number and a ``where``
when c is a signal.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.expressions.evaluate import BINARY, COMPARE
from blocks.expressions.nodes import Bin, Call, Compare, IfElse, Logic, Neg, Node, Not, Num, Var

_FUNCTIONS = {name: getattr(ops, name) for name in (*ops.UNARY, *ops.BINARY)}
_FUNCTIONS["abs"] = ops.fabs


def expression_value(node: Node, env: Mapping[str, Any]) -> Any:
    """The value of ``node`` with the names of ``env`` (floats, member arrays or traced)."""
    if isinstance(node, Num):
        return node.value
    if isinstance(node, Var):
        return env[node.name]
    if isinstance(node, Neg):
        return -expression_value(node.operand, env)
    if isinstance(node, Bin):
        left = expression_value(node.left, env)
        if node.op == "**" and isinstance(node.right, Num) and node.right.value == 2.0:
            return left * left
        return BINARY[node.op](left, expression_value(node.right, env))
    if isinstance(node, Call):
        args = [expression_value(a, env) for a in node.args]
        return _call(node.function, args)
    if isinstance(node, Compare):
        values = [expression_value(a, env) for a in node.operands]
        result = None
        for op, a, b in zip(node.ops, values, values[1:], strict=False):
            test = COMPARE[op](a, b)
            result = test if result is None else _and(result, test)
        return result
    if isinstance(node, Logic):
        values = [expression_value(a, env) for a in node.operands]
        result = _truth(values[0])
        for v in values[1:]:
            result = _and(result, _truth(v)) if node.op == "and" else _or(result, _truth(v))
        return result
    if isinstance(node, Not):
        value = _truth(expression_value(node.operand, env))
        return ~value if _elementwise(value) else not value
    if isinstance(node, IfElse):
        condition = expression_value(node.condition, env)
        if _elementwise(condition):
            then = expression_value(node.then, env)
            otherwise = expression_value(node.otherwise, env)
            return ops.where(condition, then, otherwise)
        if condition:
            return expression_value(node.then, env)
        return expression_value(node.otherwise, env)
    raise TypeError(f"not an expression node: {node!r}")


def _call(name: str, args: list[Any]) -> Any:
    if name == "sign":
        (x,) = args
        return ops.where(x > 0, 1.0, 0.0) - ops.where(x < 0, 1.0, 0.0)
    if name in ("min", "max"):
        pick = ops.minimum if name == "min" else ops.maximum
        result = args[0]
        for a in args[1:]:
            result = pick(result, a)
        return result
    return _FUNCTIONS[name](*args)


def _elementwise(value: Any) -> bool:
    """Whether ``value`` stands for many numbers or an unknown one (members, or traced):
    its logic is elementwise (``&``, ``|``, ``~``, ``where``), never Python's ``if``."""
    return ops.is_traced(value) or isinstance(value, np.ndarray)


def _truth(value: Any) -> Any:
    if not _elementwise(value):
        return bool(value)
    is_bool = value.dtype == "b" if ops.is_traced(value) else value.dtype == bool
    return value if is_bool else value != 0.0


def _and(a: Any, b: Any) -> Any:
    return a & b if _elementwise(a) or _elementwise(b) else a and b


def _or(a: Any, b: Any) -> Any:
    return a | b if _elementwise(a) or _elementwise(b) else a or b
