"""Evaluating a tree for given values of its names: floats, or numpy arrays elementwise.

This is the slow, careful path used once per parameter when a diagram is
loaded; the per-tick path is :mod:`blocks.expressions.compile`.
"""

from __future__ import annotations

import difflib
import operator
import types
from collections.abc import Callable, Collection, Mapping
from typing import Any

import numpy as np

from blocks.expressions.nodes import (
    FUNCTIONS,
    Bin,
    Call,
    Compare,
    IfElse,
    Logic,
    Neg,
    Node,
    Not,
    Num,
    Var,
)
from blocks.expressions.parse import ExpressionError


def _power(a: Any, b: Any) -> Any:
    # Objects with their own arithmetic (a python-control transfer function) take whole
    # exponents as ints; literals are floats here.
    if isinstance(b, float) and b.is_integer() and not isinstance(a, (float, int, np.ndarray)):
        return a ** int(b)
    if isinstance(a, float) and isinstance(b, (float, int)) and b == 2.0:
        return a * a  # as the compiled closure squares (x**2.0 can differ from x*x by an ulp)
    return a**b


BINARY = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "/": operator.truediv,
    "**": _power,
    "%": operator.mod,
    "//": operator.floordiv,
}
COMPARE = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
}
#: Elementwise versions of the functions, used when an argument is an array.
ARRAY_FUNCTIONS = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "asin": np.arcsin,
    "acos": np.arccos,
    "atan": np.arctan,
    "atan2": np.arctan2,
    "sinh": np.sinh,
    "cosh": np.cosh,
    "tanh": np.tanh,
    "exp": np.exp,
    "log": np.log,
    "log10": np.log10,
    "sqrt": np.sqrt,
    "abs": np.abs,
    "sign": np.sign,
    "floor": np.floor,
    "ceil": np.ceil,
    "hypot": np.hypot,
    "min": lambda *a: _reduce(np.minimum, a),
    "max": lambda *a: _reduce(np.maximum, a),
}


def _reduce(fn: Any, args: tuple) -> Any:
    result = args[0]
    for a in args[1:]:
        result = fn(result, a)
    return result


#: Called before each binary operation with the operator and both operands: raises
#: ExpressionError to refuse an operation too costly for its operands (a huge power of a
#: transfer function), before it is computed.
Guard = Callable[[str, Any, Any], None]
#: ``suggest(name, known_names)``: the known names close to an undefined one (for the message).
Suggest = Callable[[str, Collection[str]], list[str]]


def _close_names(name: str, known: Collection[str]) -> list[str]:
    return difflib.get_close_matches(name, [str(k) for k in known], n=3)


def evaluate(
    node: Node,
    env: Mapping[str, Any],
    text: str,
    guard: Guard | None = None,
    suggest: Suggest | None = None,
    functions: Mapping[str, Callable[..., Any]] | None = None,
    numpy_errors: str = "raise",
) -> Any:
    """The value of ``node`` with names from ``env``; ExpressionError for any failure.

    ``functions`` implements function names beyond (or instead of) the built-in
    ones: each is called with the evaluated arguments. ``numpy_errors`` is what
    numpy does on array arithmetic that fails (``np.errstate``): ``"raise"`` (an
    ExpressionError) or ``"ignore"`` (NaN or inf in the entries concerned).
    """
    try:
        with np.errstate(all=numpy_errors):
            evaluator = _Evaluator(env, text, guard, suggest or _close_names, functions or {})
            return evaluator.value(node)
    except ExpressionError:
        raise
    except (ArithmeticError, ValueError, TypeError, FloatingPointError) as exc:
        reason = str(exc) or type(exc).__name__
        raise ExpressionError(f"cannot evaluate {text!r}: {reason}", text=text) from exc


#: Things a name may not stand for in an expression (strings, code, containers of names).
_NOT_VALUES = (
    str,
    bytes,
    dict,
    type(None),
    type,
    types.FunctionType,
    types.BuiltinFunctionType,
    types.MethodType,
    types.ModuleType,
)


class _Evaluator:
    def __init__(
        self,
        env: Mapping[str, Any],
        text: str,
        guard: Guard | None,
        suggest: Suggest,
        functions: Mapping[str, Callable[..., Any]],
    ) -> None:
        self.env = env
        self.text = text
        self.guard = guard
        self.suggest = suggest
        self.functions = functions

    def value(self, node: Node) -> Any:
        if isinstance(node, Num):
            return node.value
        if isinstance(node, Var):
            return self.lookup(node.name)
        if isinstance(node, Neg):
            return -self.value(node.operand)
        if isinstance(node, Bin):
            left, right = self.value(node.left), self.value(node.right)
            if self.guard is not None:
                self.guard(node.op, left, right)
            return BINARY[node.op](left, right)
        if isinstance(node, Call):
            args = [self.value(a) for a in node.args]
            if node.function in self.functions:
                return self.functions[node.function](*args)
            if any(isinstance(a, np.ndarray) for a in args):
                return ARRAY_FUNCTIONS[node.function](*args)
            result = FUNCTIONS[node.function][1](*args)  # type: ignore[operator]
            return float(result) if isinstance(result, (int, bool)) else result
        if isinstance(node, Compare):
            return self.compare(node)
        if isinstance(node, Logic):
            return self.logic(node)
        if isinstance(node, Not):
            operand = self.value(node.operand)
            if isinstance(operand, np.ndarray):
                return np.logical_not(operand)
            return not operand
        if isinstance(node, IfElse):
            condition = self.value(node.condition)
            if isinstance(condition, np.ndarray):
                return np.where(condition, self.value(node.then), self.value(node.otherwise))
            return self.value(node.then) if condition else self.value(node.otherwise)
        raise TypeError(f"not an expression node: {node!r}")

    def lookup(self, name: str) -> Any:
        try:
            value = self.env[name]
        except KeyError as exc:
            close = self.suggest(name, self.env.keys())
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ExpressionError(
                f"undefined name {name!r} in {self.text!r}{hint}", text=self.text
            ) from exc
        if isinstance(value, bool):
            return float(value)
        if isinstance(value, int):
            return float(value)
        if isinstance(value, (list, tuple)):
            return np.asarray(value, dtype=float)
        if isinstance(value, (float, np.ndarray, np.floating, np.integer)):
            return value
        if not isinstance(value, _NOT_VALUES):
            return value  # an object with its own arithmetic, e.g. control.tf("s")
        raise ExpressionError(
            f"name {name!r} in {self.text!r} is a {type(value).__name__}, not a number",
            text=self.text,
        )

    def compare(self, node: Compare) -> Any:
        left = self.value(node.operands[0])
        result: Any = True
        for op, operand in zip(node.ops, node.operands[1:], strict=True):
            right = self.value(operand)
            holds = COMPARE[op](left, right)
            if isinstance(holds, np.ndarray) or isinstance(result, np.ndarray):
                result = np.logical_and(result, holds)
            else:
                result = result and holds
                if not result:
                    return False
            left = right
        return result

    def logic(self, node: Logic) -> Any:
        is_and = node.op == "and"
        result: Any = is_and
        for operand in node.operands:
            value = self.value(operand)
            if isinstance(value, np.ndarray) or isinstance(result, np.ndarray):
                result = (np.logical_and if is_and else np.logical_or)(result, value)
            elif is_and and not value:
                return False
            elif not is_and and value:
                return True
        return result
