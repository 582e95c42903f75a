"""Symbolic differentiation of an expression tree, with light simplification.

The builders ``add``, ``mul``, ... fold numbers and drop neutral terms
(0·x, 1·x, x + 0, x**1), so that d/dt of ``0.5 + 0.15*(1 - cos(pi*t/10))`` reads
``0.15 * (sin(pi * t / 10) * (pi / 10))`` rather than a page of zeros.
Comparisons and the step-like functions (floor, ceil, sign) have derivative 0
(almost everywhere); ``a if c else b`` differentiates branch by branch; min and
max pick the derivative of the branch that is active.
"""

from __future__ import annotations

import math

from blocks.expressions.nodes import (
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

ZERO = Num(0.0)
ONE = Num(1.0)
TWO = Num(2.0)


def _num(node: Node, value: float | None = None) -> bool:
    return isinstance(node, Num) and (value is None or node.value == value)


def add(a: Node, b: Node) -> Node:
    if _num(a) and _num(b):
        return Num(a.value + b.value)  # type: ignore[attr-defined]
    if _num(a, 0.0):
        return b
    if _num(b, 0.0):
        return a
    if isinstance(b, Neg):
        return sub(a, b.operand)
    return Bin("+", a, b)


def sub(a: Node, b: Node) -> Node:
    if _num(a) and _num(b):
        return Num(a.value - b.value)  # type: ignore[attr-defined]
    if _num(b, 0.0):
        return a
    if _num(a, 0.0):
        return neg(b)
    if isinstance(b, Neg):
        return add(a, b.operand)
    return Bin("-", a, b)


def neg(a: Node) -> Node:
    if _num(a):
        return Num(-a.value)  # type: ignore[attr-defined]
    if isinstance(a, Neg):
        return a.operand
    return Neg(a)


def mul(a: Node, b: Node) -> Node:
    if _num(a) and _num(b):
        return Num(a.value * b.value)  # type: ignore[attr-defined]
    if _num(a, 0.0) or _num(b, 0.0):
        return ZERO
    if _num(a, 1.0):
        return b
    if _num(b, 1.0):
        return a
    if _num(a, -1.0):
        return neg(b)
    if _num(b, -1.0):
        return neg(a)
    if isinstance(a, Neg):
        return neg(mul(a.operand, b))
    if isinstance(b, Neg):
        return neg(mul(a, b.operand))
    if _num(b):  # numbers first: 2 * x
        a, b = b, a
    if _num(a) and isinstance(b, Bin) and b.op == "*" and _num(b.left):  # c1 * (c2 * f)
        return mul(Num(a.value * b.left.value), b.right)  # type: ignore[attr-defined]
    return Bin("*", a, b)


def div(a: Node, b: Node) -> Node:
    if _num(a) and _num(b) and b.value != 0:  # type: ignore[attr-defined]
        return Num(a.value / b.value)  # type: ignore[attr-defined]
    if _num(a, 0.0):
        return ZERO
    if _num(b, 1.0):
        return a
    if isinstance(a, Neg):
        return neg(div(a.operand, b))
    return Bin("/", a, b)


def power(a: Node, b: Node) -> Node:
    if _num(b, 0.0):
        return ONE
    if _num(b, 1.0):
        return a
    if _num(a) and _num(b):
        try:
            return Num(a.value**b.value)  # type: ignore[attr-defined]
        except (OverflowError, ZeroDivisionError, ValueError):
            pass
    return Bin("**", a, b)


def call(name: str, *args: Node) -> Node:
    return Call(name, tuple(args))


_BUILD = {"+": add, "-": sub, "*": mul, "/": div, "**": power}


def derivative(node: Node, variable: str) -> Node:
    """d node / d variable, as a simplified tree."""
    d = _Differentiator(variable)
    return d.diff(node)


class _Differentiator:
    def __init__(self, variable: str) -> None:
        self.x = variable

    def diff(self, node: Node) -> Node:
        if isinstance(node, Num):
            return ZERO
        if isinstance(node, Var):
            return ONE if node.name == self.x else ZERO
        if isinstance(node, Neg):
            return neg(self.diff(node.operand))
        if isinstance(node, Bin):
            return self.binary(node)
        if isinstance(node, Call):
            return self.function(node)
        if isinstance(node, (Compare, Logic, Not)):
            return ZERO
        if isinstance(node, IfElse):
            then, otherwise = self.diff(node.then), self.diff(node.otherwise)
            if then == otherwise:
                return then
            return IfElse(node.condition, then, otherwise)
        raise TypeError(f"not an expression node: {node!r}")

    def binary(self, node: Bin) -> Node:
        a, b = node.left, node.right
        da, db = self.diff(a), self.diff(b)
        op = node.op
        if op == "+":
            return add(da, db)
        if op == "-":
            return sub(da, db)
        if op == "*":
            return add(mul(da, b), mul(a, db))
        if op == "/":
            if db == ZERO:
                return div(da, b)
            return div(sub(mul(da, b), mul(a, db)), power(b, TWO))
        if op == "**":
            if db == ZERO:  # a ** c: c a^(c-1) a'
                return mul(mul(b, power(a, sub(b, ONE))), da)
            if da == ZERO:  # c ** b: c^b log(c) b'
                return mul(mul(node, call("log", a)), db)
            return mul(node, add(mul(db, call("log", a)), div(mul(b, da), a)))
        if op == "%":  # a - floor(a/b) b
            return sub(da, mul(call("floor", div(a, b)), db))
        if op == "//":
            return ZERO
        raise TypeError(f"unknown operator {op!r}")

    def function(self, node: Call) -> Node:
        name, args = node.function, node.args
        if name in ("min", "max"):
            return self.extremum(node)
        if name in ("floor", "ceil", "sign"):
            return ZERO
        if name == "atan2":  # d atan2(y, x) = (x dy - y dx) / (x² + y²)
            y, x = args
            dy, dx = self.diff(y), self.diff(x)
            return div(sub(mul(x, dy), mul(y, dx)), add(power(x, TWO), power(y, TWO)))
        if name == "hypot":
            a, b = args
            return div(add(mul(a, self.diff(a)), mul(b, self.diff(b))), node)
        (a,) = args
        da = self.diff(a)
        if da == ZERO:
            return ZERO
        return mul(self.outer(name, a, node), da)

    def outer(self, name: str, a: Node, node: Node) -> Node:
        """f'(a) for a function of one argument."""
        if name == "sin":
            return call("cos", a)
        if name == "cos":
            return neg(call("sin", a))
        if name == "tan":
            return add(ONE, power(node, TWO))
        if name == "asin":
            return div(ONE, call("sqrt", sub(ONE, power(a, TWO))))
        if name == "acos":
            return neg(div(ONE, call("sqrt", sub(ONE, power(a, TWO)))))
        if name == "atan":
            return div(ONE, add(ONE, power(a, TWO)))
        if name == "sinh":
            return call("cosh", a)
        if name == "cosh":
            return call("sinh", a)
        if name == "tanh":
            return sub(ONE, power(node, TWO))
        if name == "exp":
            return node
        if name == "log":
            return div(ONE, a)
        if name == "log10":
            return div(ONE, mul(Num(math.log(10.0)), a))
        if name == "sqrt":
            return div(ONE, mul(TWO, node))
        if name == "abs":
            return call("sign", a)
        raise TypeError(f"no derivative rule for {name}()")

    def extremum(self, node: Call) -> Node:
        """min/max: the derivative of whichever argument is the extremum."""
        first, *rest = node.args
        if not rest:
            return self.diff(first)
        remainder = Call(node.function, tuple(rest)) if len(rest) > 1 else rest[0]
        op = "<=" if node.function == "min" else ">="
        then, otherwise = self.diff(first), self.diff(remainder)
        if then == otherwise:
            return then
        return IfElse(Compare((op,), (first, remainder)), then, otherwise)


def simplify_binary(op: str, a: Node, b: Node) -> Node:
    """A binary node through the simplifying builders (for the arithmetic operators)."""
    build = _BUILD.get(op)
    return build(a, b) if build else Bin(op, a, b)
