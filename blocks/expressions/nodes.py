"""The expression tree: immutable nodes, the whitelist of functions, and the printer.

Numbers are floats (an integer literal becomes a float, so ``10**10**10``
overflows at once instead of building a huge integer). Names are free
variables, except the constants ``pi``, ``e``, ``tau`` and ``inf``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: Constants every expression knows; a diagram parameter cannot take these names.
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e, "tau": math.tau, "inf": math.inf}


def _sign(x: float) -> float:
    return (x > 0) - (x < 0) + 0.0


#: Function name -> (number of arguments, scalar implementation).
FUNCTIONS: dict[str, tuple[int, object]] = {
    "sin": (1, math.sin),
    "cos": (1, math.cos),
    "tan": (1, math.tan),
    "asin": (1, math.asin),
    "acos": (1, math.acos),
    "atan": (1, math.atan),
    "atan2": (2, math.atan2),
    "sinh": (1, math.sinh),
    "cosh": (1, math.cosh),
    "tanh": (1, math.tanh),
    "exp": (1, math.exp),
    "log": (1, math.log),
    "log10": (1, math.log10),
    "sqrt": (1, math.sqrt),
    "abs": (1, abs),
    "sign": (1, _sign),
    "floor": (1, lambda x: float(math.floor(x))),
    "ceil": (1, lambda x: float(math.ceil(x))),
    "hypot": (2, math.hypot),
    "min": (-2, min),  # negative: at least that many arguments
    "max": (-2, max),
}

BINARY_OPS = ("+", "-", "*", "/", "**", "%", "//")
COMPARE_OPS = ("<", "<=", ">", ">=", "==", "!=")


class Node:
    """Base of the expression nodes (structural equality, hashable)."""

    __slots__ = ()


@dataclass(frozen=True, slots=True)
class Num(Node):
    """A number; ``name`` keeps the spelling of a named constant (pi) for printing."""

    value: float
    name: str = field(default="", compare=False)


@dataclass(frozen=True, slots=True)
class Var(Node):
    name: str


@dataclass(frozen=True, slots=True)
class Neg(Node):
    operand: Node


@dataclass(frozen=True, slots=True)
class Bin(Node):
    op: str
    left: Node
    right: Node


@dataclass(frozen=True, slots=True)
class Call(Node):
    function: str
    args: tuple[Node, ...]


@dataclass(frozen=True, slots=True)
class Compare(Node):
    """A chain ``a < b <= c``: ``ops`` has one entry fewer than ``operands``."""

    ops: tuple[str, ...]
    operands: tuple[Node, ...]


@dataclass(frozen=True, slots=True)
class Logic(Node):
    """``a and b and ...`` or ``a or b or ...``."""

    op: str
    operands: tuple[Node, ...]


@dataclass(frozen=True, slots=True)
class Not(Node):
    operand: Node


@dataclass(frozen=True, slots=True)
class IfElse(Node):
    """``then if condition else otherwise``."""

    condition: Node
    then: Node
    otherwise: Node


def free_names(node: Node) -> frozenset[str]:
    """The variable names in ``node`` (constants such as pi are not variables)."""
    found: set[str] = set()
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, Var):
            found.add(n.name)
        else:
            stack.extend(children(n))
    return frozenset(found)


def children(node: Node) -> tuple[Node, ...]:
    """The direct sub-nodes of ``node``."""
    if isinstance(node, (Neg, Not)):
        return (node.operand,)
    if isinstance(node, Bin):
        return (node.left, node.right)
    if isinstance(node, Call):
        return node.args
    if isinstance(node, (Compare, Logic)):
        return node.operands
    if isinstance(node, IfElse):
        return (node.condition, node.then, node.otherwise)
    return ()


def with_children(node: Node, kids: tuple[Node, ...]) -> Node:
    """``node`` with its direct sub-nodes (in the order :func:`children` gives) replaced by
    ``kids``: for rewriting a tree from its leaves up."""
    if isinstance(node, (Neg, Not)):
        return type(node)(kids[0])
    if isinstance(node, Bin):
        return Bin(node.op, kids[0], kids[1])
    if isinstance(node, Call):
        return Call(node.function, kids)
    if isinstance(node, Compare):
        return Compare(node.ops, kids)
    if isinstance(node, Logic):
        return Logic(node.op, kids)
    if isinstance(node, IfElse):
        return IfElse(*kids)
    return node


# -- printing ------------------------------------------------------------------------------

_PRECEDENCE = {
    "if": 1,
    "or": 2,
    "and": 3,
    "not": 4,
    "cmp": 5,
    "+": 6,
    "-": 6,
    "*": 7,
    "/": 7,
    "%": 7,
    "//": 7,
    "neg": 8,
    "**": 9,
    "atom": 10,
}


def to_text(node: Node) -> str:
    """Source text of ``node`` that parses back to the same tree."""
    return _text(node)[0]


def _number(value: float) -> str:
    if math.isinf(value):
        return "inf" if value > 0 else "(-inf)"
    if value == int(value) and abs(value) < 1e16:
        return str(int(value))
    return repr(value)


def _text(node: Node) -> tuple[str, int]:
    if isinstance(node, Num):
        if node.name:
            return node.name, _PRECEDENCE["atom"]
        if node.value < 0 or math.isnan(node.value):
            return f"({_number(node.value)})", _PRECEDENCE["atom"]
        return _number(node.value), _PRECEDENCE["atom"]
    if isinstance(node, Var):
        return node.name, _PRECEDENCE["atom"]
    if isinstance(node, Call):
        return f"{node.function}({', '.join(to_text(a) for a in node.args)})", _PRECEDENCE["atom"]
    if isinstance(node, Neg):
        p = _PRECEDENCE["neg"]
        return f"-{_wrap(node.operand, p, strict=False)}", p
    if isinstance(node, Bin):
        p = _PRECEDENCE[node.op]
        if node.op == "**":  # right-associative, binds tighter than a unary minus on its left
            left = _wrap(node.left, p, strict=True)
            right = _wrap(node.right, _PRECEDENCE["neg"], strict=False)
        else:
            left = _wrap(node.left, p, strict=False)
            right = _wrap(node.right, p, strict=True)
        return f"{left} {node.op} {right}", p
    if isinstance(node, Compare):
        p = _PRECEDENCE["cmp"]
        parts = [_wrap(node.operands[0], p, strict=True)]
        for op, operand in zip(node.ops, node.operands[1:], strict=True):
            parts += [op, _wrap(operand, p, strict=True)]
        return " ".join(parts), p
    if isinstance(node, Logic):
        p = _PRECEDENCE[node.op]
        return f" {node.op} ".join(_wrap(o, p, strict=True) for o in node.operands), p
    if isinstance(node, Not):
        p = _PRECEDENCE["not"]
        return f"not {_wrap(node.operand, p, strict=False)}", p
    if isinstance(node, IfElse):
        p = _PRECEDENCE["if"]
        return (
            f"{_wrap(node.then, p, strict=True)} if {_wrap(node.condition, p, strict=True)} "
            f"else {_wrap(node.otherwise, p, strict=False)}",
            p,
        )
    raise TypeError(f"not an expression node: {node!r}")


def _wrap(node: Node, outer: int, *, strict: bool) -> str:
    text, inner = _text(node)
    if inner < outer or (strict and inner == outer):
        return f"({text})"
    return text
