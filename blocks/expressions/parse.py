"""From text to an expression tree, through Python's ``ast`` and a whitelist of node types.

Nothing is ever evaluated by Python here: ``ast.parse`` only builds a syntax
tree, which is walked node by node; any node type not listed below (attribute
access, subscripts, lambdas, comprehensions, strings, keyword arguments, ...)
is refused with an error that quotes the offending text.
"""

from __future__ import annotations

import ast
import difflib
from collections.abc import Mapping

from blocks.errors import ParameterError
from blocks.expressions.nodes import (
    CONSTANTS,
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

#: Longest expression text accepted (characters); longer ones are refused, not parsed.
MAX_LENGTH = 10_000
#: Deepest nesting of operations accepted (evaluation, compiled closures and derivatives
#: recurse along it, and must stay well inside Python's recursion limit).
MAX_DEPTH = 100

_BINARY = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.Pow: "**",
    ast.Mod: "%",
    ast.FloorDiv: "//",
}
_COMPARE = {
    ast.Lt: "<",
    ast.LtE: "<=",
    ast.Gt: ">",
    ast.GtE: ">=",
    ast.Eq: "==",
    ast.NotEq: "!=",
}
_REFUSED = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscripts",
    ast.Lambda: "lambdas",
    ast.Starred: "starred arguments",
    ast.ListComp: "comprehensions",
    ast.SetComp: "comprehensions",
    ast.DictComp: "comprehensions",
    ast.GeneratorExp: "comprehensions",
    ast.NamedExpr: "assignments",
    ast.JoinedStr: "strings",
    ast.List: "lists (write a vector as a YAML list)",
    ast.Tuple: "tuples (write a vector as a YAML list)",
    ast.Dict: "dicts",
    ast.Set: "sets",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.Slice: "slices",
}


class ExpressionError(ParameterError):
    """An expression that cannot be parsed, is not allowed, or cannot be evaluated.

    ``text`` is the whole expression; ``column`` (1-based, or None) is where in
    it the problem starts.
    """

    def __init__(self, message: str, *, text: str = "", column: int | None = None) -> None:
        super().__init__(message)
        self.text = text
        self.column = column


def parse(text: str, functions: Mapping[str, int] | None = None, signals: bool = False) -> Node:
    """The tree of ``text``; ExpressionError naming what is wrong and where.

    ``functions`` adds function names with their argument counts (as in
    :data:`FUNCTIONS`: negative means at least that many), taking precedence
    over the built-in ones of the same name. ``signals`` accepts signal
    references ``block.port`` and ``block.port[i]`` (a whole-number literal
    index), each read as one name, e.g. ``Var("arm.F[0]")``.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"an expression is a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_LENGTH} characters", text=text[:40])
    source = text.strip()
    if not source:
        raise ExpressionError("empty expression", text=text)
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        column = exc.offset if exc.lineno == 1 else None
        where = f" at column {column}" if column else ""
        raise ExpressionError(
            f"invalid expression {source!r}: {exc.msg}{where}", text=source, column=column
        ) from exc
    except (ValueError, RecursionError, MemoryError) as exc:
        raise ExpressionError(
            f"invalid expression {_short(source)}: {type(exc).__name__}", text=source
        ) from exc
    try:
        return _Converter(source, functions or {}, signals).convert(tree.body)
    except RecursionError as exc:
        raise ExpressionError(f"expression {_short(source)} is nested too deeply") from exc


def _short(text: str) -> str:
    return repr(text if len(text) <= 60 else text[:57] + "...")


class _Converter:
    def __init__(self, source: str, functions: Mapping[str, int], signals: bool) -> None:
        self.source = source
        self.depth = 0
        self.arities = {name: arity for name, (arity, _f) in FUNCTIONS.items()} | dict(functions)
        self.signals = signals

    def refuse(self, node: ast.AST, what: str) -> ExpressionError:
        segment = ast.get_source_segment(self.source, node) or type(node).__name__
        column = getattr(node, "col_offset", None)
        col = column + 1 if column is not None else None
        where = "" if segment == self.source else f": {segment!r}"
        if col is not None and segment != self.source:
            where += f" (column {col})"
        return ExpressionError(
            f"{what} in {self.source!r}{where}",
            text=self.source,
            column=col,
        )

    def convert(self, node: ast.AST) -> Node:
        method = getattr(self, f"_{type(node).__name__}", None)
        if method is None:
            reason = _REFUSED.get(type(node), f"{type(node).__name__} is")
            raise self.refuse(node, f"{reason} not allowed")
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ExpressionError(
                f"expression {_short(self.source)} nests operations more than {MAX_DEPTH} deep",
                text=self.source,
            )
        try:
            return method(node)
        finally:
            self.depth -= 1

    def _Constant(self, node: ast.Constant) -> Node:
        value = node.value
        if isinstance(value, bool):
            return Num(1.0 if value else 0.0)
        if isinstance(value, (int, float)):
            try:
                return Num(float(value))
            except OverflowError as exc:
                raise self.refuse(node, "number too large") from exc
        kind = "strings" if isinstance(value, str) else f"{type(value).__name__} constants"
        raise self.refuse(node, f"{kind} not allowed")

    def _Name(self, node: ast.Name) -> Node:
        if node.id.startswith("_"):
            raise self.refuse(node, "names beginning with an underscore are not allowed")
        if node.id in CONSTANTS:
            return Num(CONSTANTS[node.id], node.id)
        return Var(node.id)

    def _Attribute(self, node: ast.Attribute) -> Node:
        """``block.port``, with ``signals``: one name (the block scoped, inside a subsystem:
        ``controller.impedance.xa``)."""
        if not self.signals:
            raise self.refuse(node, "attribute access not allowed")
        names, inner = [node.attr], node.value
        while isinstance(inner, ast.Attribute):
            names.append(inner.attr)
            inner = inner.value
        if not isinstance(inner, ast.Name) or any(n.startswith("_") for n in [inner.id, *names]):
            raise self.refuse(node, "a signal is written block.port or block.port[i]")
        return Var(".".join([inner.id, *reversed(names)]))

    def _Subscript(self, node: ast.Subscript) -> Node:
        """``block.port[i]``, with ``signals``: one name."""
        index = node.slice
        whole = (
            isinstance(index, ast.Constant)
            and isinstance(index.value, int)
            and not isinstance(index.value, bool)
        )
        if not self.signals:
            raise self.refuse(node, "subscripts not allowed")
        if not isinstance(node.value, ast.Attribute) or not whole:
            raise self.refuse(node, "a component is written block.port[i], i a whole number")
        signal = self._Attribute(node.value)
        return Var(f"{signal.name}[{index.value}]")

    def _UnaryOp(self, node: ast.UnaryOp) -> Node:
        operand = self.convert(node.operand)
        if isinstance(node.op, ast.UAdd):
            return operand
        if isinstance(node.op, ast.USub):
            if isinstance(operand, Num):
                return Num(-operand.value)
            return Neg(operand)
        if isinstance(node.op, ast.Not):
            return Not(operand)
        raise self.refuse(node, "bitwise operators are not allowed")

    def _BinOp(self, node: ast.BinOp) -> Node:
        op = _BINARY.get(type(node.op))
        if op is None:
            raise self.refuse(node, f"operator {type(node.op).__name__} is not allowed")
        return Bin(op, self.convert(node.left), self.convert(node.right))

    def _Compare(self, node: ast.Compare) -> Node:
        ops = []
        for op in node.ops:
            name = _COMPARE.get(type(op))
            if name is None:
                raise self.refuse(node, f"comparison {type(op).__name__} is not allowed")
            ops.append(name)
        operands = (self.convert(node.left), *(self.convert(c) for c in node.comparators))
        return Compare(tuple(ops), operands)

    def _BoolOp(self, node: ast.BoolOp) -> Node:
        op = "and" if isinstance(node.op, ast.And) else "or"
        return Logic(op, tuple(self.convert(v) for v in node.values))

    def _IfExp(self, node: ast.IfExp) -> Node:
        return IfElse(self.convert(node.test), self.convert(node.body), self.convert(node.orelse))

    def _Call(self, node: ast.Call) -> Node:
        if not isinstance(node.func, ast.Name):
            raise self.refuse(node, "only calls of the math functions are allowed")
        name = node.func.id
        if name not in self.arities:
            close = difflib.get_close_matches(name, list(self.arities), n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            known = ", ".join(sorted(self.arities))
            raise self.refuse(node, f"unknown function {name!r}{hint} (known: {known})")
        if node.keywords:
            raise self.refuse(node, "keyword arguments are not allowed")
        args = tuple(self.convert(a) for a in node.args)
        arity = self.arities[name]
        if (arity >= 0 and len(args) != arity) or (arity < 0 and len(args) < -arity):
            wanted = f"{arity}" if arity >= 0 else f"at least {-arity}"
            raise self.refuse(node, f"{name}() takes {wanted} arguments, got {len(args)}")
        return Call(name, args)
