"""Compiling a tree into a fast Python closure of its variables (no ``eval``, no code objects).

Each node becomes a small closure over its children's closures; subtrees
without variables are folded into floats first, and the common shapes
(``c * x``, ``x + f(x)``, ``sin(x)``) get closures that skip a call level.
With one variable the closures take it directly; with several they take the
tuple of values. Arithmetic is on Python floats with :mod:`math`; this is the
path a block calls at every tick.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from operator import itemgetter
from typing import Any

from blocks.expressions.evaluate import BINARY, COMPARE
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
    children,
    free_names,
)
from blocks.expressions.parse import ExpressionError

Fn = Callable[[Any], Any]


class _Const:
    """A folded subtree: a float known at compile time."""

    __slots__ = ("value",)

    def __init__(self, value: float) -> None:
        self.value = value


class _Arg:
    """The variable itself (single-variable closures take it directly)."""


_ARG = _Arg()
Compiled = _Const | _Arg | Fn


def compile_tree(
    node: Node, variables: Sequence[str], constants: Mapping[str, float], text: str
) -> Callable[..., Any]:
    """A function of ``variables`` (positional, in order) computing ``node``."""
    variables = list(variables)
    if len(set(variables)) != len(variables):
        raise ExpressionError(f"variables listed twice: {variables}", text=text)
    unknown = sorted(free_names(node) - set(variables) - set(constants))
    if unknown:
        raise ExpressionError(
            f"undefined name{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))} "
            f"in {text!r}; known are the variables {variables} and the constants "
            f"{sorted(constants)}",
            text=text,
        )
    values = {k: float(v) for k, v in constants.items() if k not in variables}
    builder = _Builder(variables, values, text)
    body = builder.build(node)
    n = len(variables)
    if isinstance(body, _Const):
        value = body.value
        if n == 0:
            return lambda: value
        if n == 1:
            return lambda x: value
        return lambda *v: value
    if n == 1:
        return (lambda x: x) if isinstance(body, _Arg) else body
    fn = body

    def call(*v: Any) -> Any:
        return fn(v)

    return call


class _Builder:
    def __init__(self, variables: list[str], constants: dict[str, float], text: str) -> None:
        self.variables = variables
        self.constants = constants
        self.single = len(variables) == 1
        self.text = text

    def fn(self, c: Compiled) -> Fn:
        """A closure for ``c`` whatever its kind."""
        if isinstance(c, _Const):
            value = c.value
            return lambda x: value
        if isinstance(c, _Arg):
            return lambda x: x
        return c

    def build(self, node: Node) -> Compiled:
        if isinstance(node, Num):
            return _Const(node.value)
        if isinstance(node, Var):
            if node.name in self.constants:
                return _Const(self.constants[node.name])
            i = self.variables.index(node.name)
            return _ARG if self.single else itemgetter(i)
        if isinstance(node, Call) and len(node.args) == 1 and isinstance(node.args[0], Bin):
            fused = self.call_of_binary(node.function, node.args[0])
            if fused is not None:
                return fused
        parts = [self.build(c) for c in children(node)]
        if all(isinstance(p, _Const) for p in parts):
            return _Const(self.fold(node, [p.value for p in parts]))  # type: ignore[union-attr]
        if isinstance(node, Neg):
            return self.negate(parts[0])
        if isinstance(node, Bin):
            return self.binary(node.op, parts[0], parts[1])
        if isinstance(node, Call):
            return self.call(node.function, parts)
        if isinstance(node, Compare):
            return self.compare(node.ops, [self.fn(p) for p in parts])
        if isinstance(node, Logic):
            return self.logic(node.op, [self.fn(p) for p in parts])
        if isinstance(node, Not):
            f = self.fn(parts[0])
            return lambda x: not f(x)
        if isinstance(node, IfElse):
            cond, then, otherwise = (self.fn(p) for p in parts)
            return lambda x: then(x) if cond(x) else otherwise(x)
        raise TypeError(f"not an expression node: {node!r}")

    def fold(self, node: Node, values: list[float]) -> float:
        """Evaluate a node whose operands are all known numbers."""
        try:
            if isinstance(node, Neg):
                return -values[0]
            if isinstance(node, Bin):
                return BINARY[node.op](*values)
            if isinstance(node, Call):
                return FUNCTIONS[node.function][1](*values)  # type: ignore[operator]
            if isinstance(node, Compare):
                return float(_chain(node.ops, values))
            if isinstance(node, Logic):
                return float(all(values) if node.op == "and" else any(values))
            if isinstance(node, Not):
                return float(not values[0])
            if isinstance(node, IfElse):
                return values[1] if values[0] else values[2]
        except (ArithmeticError, ValueError) as exc:
            raise ExpressionError(
                f"cannot evaluate the constant part of {self.text!r}: {exc}", text=self.text
            ) from exc
        raise TypeError(f"not an expression node: {node!r}")

    def negate(self, a: Compiled) -> Compiled:
        if isinstance(a, _Arg):
            return lambda x: -x
        f = self.fn(a)
        return lambda x: -f(x)

    def call(self, name: str, parts: list[Compiled]) -> Compiled:
        impl = FUNCTIONS[name][1]
        if len(parts) == 1:
            (a,) = parts
            if isinstance(a, _Arg):
                return impl  # type: ignore[return-value]
            f = self.fn(a)
            return lambda x: impl(f(x))  # type: ignore[operator]
        if len(parts) == 2:
            f, g = self.fn(parts[0]), self.fn(parts[1])
            return lambda x: impl(f(x), g(x))  # type: ignore[operator]
        fs = [self.fn(p) for p in parts]
        return lambda x: impl(*[f(x) for f in fs])  # type: ignore[operator]

    def call_of_binary(self, name: str, arg: Bin) -> Compiled | None:
        """``sin(c * x)``, ``cos(f(x) / c)``, ...: one closure for the call and its argument."""
        table = _CALL_SHAPES.get(arg.op)
        if table is None:
            return None
        a, b = self.build(arg.left), self.build(arg.right)
        make = table.get(_shape(a) + _shape(b))
        if make is None:
            return None
        return make(FUNCTIONS[name][1], _payload(a), _payload(b))

    def compare(self, ops: tuple[str, ...], fs: list[Fn]) -> Fn:
        if len(ops) == 1:
            test = COMPARE[ops[0]]
            f, g = fs
            return lambda x: test(f(x), g(x))
        return lambda x: _chain(ops, [f(x) for f in fs])

    def logic(self, op: str, fs: list[Fn]) -> Fn:
        if op == "and":
            return lambda x: all(f(x) for f in fs)
        return lambda x: any(f(x) for f in fs)

    def binary(self, op: str, a: Compiled, b: Compiled) -> Compiled:
        table = _SHAPES.get(op)
        if table is None:
            fn = BINARY[op]
            f, g = self.fn(a), self.fn(b)
            return lambda x: fn(f(x), g(x))
        shape = _shape(a) + _shape(b)
        if op == "**" and shape[1] == "c" and b.value == 2.0:  # type: ignore[union-attr]
            return _square(a)
        make = table.get(shape)
        if make is None:  # shapes without a special closure: the general one
            shape, a, b = "ff", self.fn(a), self.fn(b)
            make = table["ff"]
        return make(_payload(a), _payload(b))


def _square(a: Compiled) -> Fn:
    if isinstance(a, _Arg):
        return lambda x: x * x
    f = a

    def square(x: Any) -> Any:
        y = f(x)  # type: ignore[operator]
        return y * y

    return square


def _chain(ops: Sequence[str], values: Sequence[Any]) -> bool:
    return all(COMPARE[op](a, b) for op, a, b in zip(ops, values, values[1:], strict=False))


def _shape(c: Compiled) -> str:
    if isinstance(c, _Const):
        return "c"
    if isinstance(c, _Arg):
        return "v"
    return "f"


def _payload(c: Compiled) -> Any:
    return c.value if isinstance(c, _Const) else c


# Closures per operator and operand shape: c = folded number, v = the single variable,
# f = a closure. Written out so that each does one Python-level call per child at most.
_SHAPES: dict[str, dict[str, Callable[[Any, Any], Fn]]] = {
    "+": {
        "ff": lambda f, g: lambda x: f(x) + g(x),
        "cf": lambda c, g: lambda x: c + g(x),
        "fc": lambda f, c: lambda x: f(x) + c,
        "cv": lambda c, _: lambda x: c + x,
        "vc": lambda _, c: lambda x: x + c,
        "vf": lambda _, g: lambda x: x + g(x),
        "fv": lambda f, _: lambda x: f(x) + x,
        "vv": lambda _a, _b: lambda x: x + x,
    },
    "-": {
        "ff": lambda f, g: lambda x: f(x) - g(x),
        "cf": lambda c, g: lambda x: c - g(x),
        "fc": lambda f, c: lambda x: f(x) - c,
        "cv": lambda c, _: lambda x: c - x,
        "vc": lambda _, c: lambda x: x - c,
        "vf": lambda _, g: lambda x: x - g(x),
        "fv": lambda f, _: lambda x: f(x) - x,
        "vv": lambda _a, _b: lambda x: x - x,
    },
    "*": {
        "ff": lambda f, g: lambda x: f(x) * g(x),
        "cf": lambda c, g: lambda x: c * g(x),
        "fc": lambda f, c: lambda x: f(x) * c,
        "cv": lambda c, _: lambda x: c * x,
        "vc": lambda _, c: lambda x: x * c,
        "vf": lambda _, g: lambda x: x * g(x),
        "fv": lambda f, _: lambda x: f(x) * x,
        "vv": lambda _a, _b: lambda x: x * x,
    },
    "/": {
        "ff": lambda f, g: lambda x: f(x) / g(x),
        "cf": lambda c, g: lambda x: c / g(x),
        "fc": lambda f, c: lambda x: f(x) / c,
        "cv": lambda c, _: lambda x: c / x,
        "vc": lambda _, c: lambda x: x / c,
        "vf": lambda _, g: lambda x: x / g(x),
        "fv": lambda f, _: lambda x: f(x) / x,
        "vv": lambda _a, _b: lambda x: x / x,
    },
    "**": {
        "ff": lambda f, g: lambda x: f(x) ** g(x),
        "cf": lambda c, g: lambda x: c ** g(x),
        "fc": lambda f, c: lambda x: f(x) ** c,
        "cv": lambda c, _: lambda x: c**x,
        "vc": lambda _, c: lambda x: x**c,
    },
}

# A one-argument function of a binary operation, fused into one closure (same arithmetic,
# one call level less): g is the function, c a folded number, f a closure.
_CALL_SHAPES: dict[str, dict[str, Callable[[Any, Any, Any], Fn]]] = {
    "+": {
        "cv": lambda g, c, _: lambda x: g(c + x),
        "vc": lambda g, _, c: lambda x: g(x + c),
        "cf": lambda g, c, f: lambda x: g(c + f(x)),
        "fc": lambda g, f, c: lambda x: g(f(x) + c),
    },
    "-": {
        "cv": lambda g, c, _: lambda x: g(c - x),
        "vc": lambda g, _, c: lambda x: g(x - c),
        "cf": lambda g, c, f: lambda x: g(c - f(x)),
        "fc": lambda g, f, c: lambda x: g(f(x) - c),
    },
    "*": {
        "cv": lambda g, c, _: lambda x: g(c * x),
        "vc": lambda g, _, c: lambda x: g(x * c),
        "cf": lambda g, c, f: lambda x: g(c * f(x)),
        "fc": lambda g, f, c: lambda x: g(f(x) * c),
    },
    "/": {
        "cv": lambda g, c, _: lambda x: g(c / x),
        "vc": lambda g, _, c: lambda x: g(x / c),
        "cf": lambda g, c, f: lambda x: g(c / f(x)),
        "fc": lambda g, f, c: lambda x: g(f(x) / c),
    },
}
