"""Exact derivatives of a traced program: forward-mode differentiation of its nodes.

A traced :class:`~blocks.engine.trace.ir.Program` is straight-line SSA, so the
chain rule applies node by node, top to bottom: :func:`differentiate` computes,
in one pass, every needed node's value (with the Python engine's float
semantics, bit for bit) and its derivative row, a dense numpy vector with one
entry per chosen leaf (the *seeds*: state components, held values, ``arg``
leaves). A row that is identically zero (a constant, the time, a condition) is
not stored; :meth:`Evaluation.row` gives it as zeros.

The rules, with a, b the arguments and a', b' their rows:

* ``add``/``sub``/``mul``/``div``/``neg``: the usual ones; ``pow``: b·a^(b−1)·a'
  plus a^b·ln(a)·b' where the exponent varies (a negative base with a varying
  exponent has no real derivative: :class:`NotDifferentiable`);
* ``select``: the row of the branch taken (the condition has no derivative);
* comparisons, ``and``/``or``/``not`` and ``b2f``: no derivative (a condition is
  piecewise constant);
* ``floor``, ``ceil`` and ``floordiv``: 0 — true almost everywhere (everywhere
  but at the jumps, where there is none); ``mod``: a mod b = a − b·⌊a/b⌋, so
  a' − ⌊a/b⌋·b' almost everywhere (1 in a, not 0);
* ``fabs``: sign(a)·a', 0 at a = 0 (a subgradient: |a| has no derivative there);
* a call of an :mod:`blocks.engine.ops` function: its analytic derivative
  (:data:`CALL_RULES`).

An op or ops function without a rule (an opaque call, a function added to ops
later) raises :class:`NoDerivativeRule` naming it, and a point where a rule is
undefined (√ at 0, log at 0) :class:`NotDifferentiable`: the analyses then fall
back to finite differences and say why.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from blocks.engine.ops import ceil_float, floor_float
from blocks.engine.trace.ir import Node, Program, is_member_constant

Row = np.ndarray | None  # a derivative row; None is identically zero


class JacobianError(ValueError):
    """A program cannot be differentiated exactly at this point (see the subclasses)."""


class NoDerivativeRule(JacobianError):
    """An op of the program has no derivative rule (the message names the op and its block)."""


class NotDifferentiable(JacobianError):
    """A rule is undefined at the point evaluated (√ or log at 0, a negative base of pow)."""


@dataclass(frozen=True)
class Seeds:
    """The leaves to differentiate with respect to: one column each, in this order.

    ``states`` are flat state indices (``state`` leaves), ``held`` flat value
    indices (``held`` leaves), ``args`` indices of ``arg`` leaves.
    """

    states: tuple[int, ...] = ()
    held: tuple[int, ...] = ()
    args: tuple[int, ...] = ()

    @property
    def size(self) -> int:
        """The number of columns of every derivative row."""
        return len(self.states) + len(self.held) + len(self.args)

    def column(self, op: str, index: int) -> int | None:
        """The column of the leaf ``op`` (``state``/``held``/``arg``) with this index, or None."""
        groups = {"state": (0, self.states), "held": (1, self.held), "arg": (2, self.args)}
        if op not in groups:
            return None
        group, indices = groups[op]
        if index not in indices:
            return None
        start = (0, len(self.states), len(self.states) + len(self.held))[group]
        return start + indices.index(index)


@dataclass
class Evaluation:
    """The values and derivative rows of the nodes :func:`differentiate` needed.

    ``values[i]`` is node i's value (float, or bool for a condition; None where
    the node was not needed); ``rows[i]`` its derivative row (None: zero).
    """

    values: list[float | bool | None]
    rows: list[Row]
    columns: int

    def row(self, node: int) -> np.ndarray:
        """The derivative of node ``node`` with respect to the seeds, a dense vector."""
        r = self.rows[node]
        return np.zeros(self.columns) if r is None else r.copy()

    def jacobian(self, nodes: Sequence[int]) -> np.ndarray:
        """The rows of ``nodes`` stacked: d(node values)/d(seeds), shape (len(nodes), columns)."""
        out = np.zeros((len(nodes), self.columns))
        for k, n in enumerate(nodes):
            r = self.rows[n]
            if r is not None:
                out[k] = r
        return out

    def value(self, node: int) -> float:
        """The value of node ``node`` as a float (a condition as 0.0 or 1.0)."""
        return float(self.values[node])


def differentiate(
    program: Program,
    outputs: Sequence[int],
    seeds: Seeds,
    *,
    t: float,
    states: Sequence[float],
    held: Sequence[float],
    args: Sequence[float] = (),
    block_names: Sequence[str] = (),
) -> Evaluation:
    """Values and derivative rows of the nodes that ``outputs`` need, in one forward pass.

    ``t`` (s), ``states`` (the flat state vector), ``held`` (the flat value
    vector) and ``args`` are the values of the program's leaves; constants are
    the program's own. Only nodes that some output reads are evaluated.
    ``block_names`` (the diagram's, in order) name the block of a failing node.
    """
    nodes = program.nodes
    needed = _needed(nodes, outputs)
    n_cols = seeds.size
    values: list[float | bool | None] = [None] * len(nodes)
    rows: list[Row] = [None] * len(nodes)
    for i, node in enumerate(nodes):
        if not needed[i]:
            continue
        try:
            values[i], rows[i] = _step(node, values, rows, seeds, n_cols, t, states, held, args)
        except JacobianError as exc:
            raise type(exc)(f"{exc} ({_origin(program, i, block_names)})") from None
        except (ArithmeticError, ValueError) as exc:
            raise NotDifferentiable(
                f"{_describe(node)} failed at this point: {exc} "
                f"({_origin(program, i, block_names)})"
            ) from exc
    return Evaluation(values, rows, n_cols)


def _needed(nodes: list[Node], outputs: Sequence[int]) -> list[bool]:
    needed = [False] * len(nodes)
    stack = list(outputs)
    while stack:
        i = stack.pop()
        if not needed[i]:
            needed[i] = True
            stack.extend(nodes[i].args)
    return needed


def _step(
    node: Node,
    values: list,
    rows: list[Row],
    seeds: Seeds,
    n_cols: int,
    t: float,
    states: Sequence[float],
    held: Sequence[float],
    args: Sequence[float],
) -> tuple[float | bool, Row]:
    """The value and row of one node from those of its arguments."""
    op = node.op
    if op == "const":
        if is_member_constant(node.attr):
            raise JacobianError("a constant with one value per member: differentiate one run")
        return float(node.attr), None
    if op == "time":
        return float(t), None
    if op in ("state", "held", "arg"):
        source = {"state": states, "held": held, "arg": args}[op]
        column = seeds.column(op, node.attr)
        if column is None:
            return float(source[node.attr]), None
        row = np.zeros(n_cols)
        row[column] = 1.0
        return float(source[node.attr]), row
    a = [values[j] for j in node.args]
    da = [rows[j] for j in node.args]
    if op in _CONDITIONS:
        return _CONDITIONS[op](*a), None
    if op == "b2f":
        return (1.0 if a[0] else 0.0), None
    if op == "select":
        return (a[1], da[1]) if a[0] else (a[2], da[2])
    if op == "neg":
        return -a[0], _scaled(-1.0, da[0])
    if op in _ARITHMETIC:
        return _ARITHMETIC[op](a[0], a[1], da[0], da[1])
    if op == "call":
        rule = CALL_RULES.get(node.attr)
        if rule is None:
            raise NoDerivativeRule(f"the ops function {node.attr!r} has no derivative rule")
        return rule(a, da)
    raise NoDerivativeRule(f"the op {op!r} has no derivative rule")


# -- rows -------------------------------------------------------------------------------------


def _scaled(c: float, r: Row) -> Row:
    return None if r is None else c * r


def _combine(ca: float, ra: Row, cb: float, rb: Row) -> Row:
    """ca·ra + cb·rb, None when both rows are zero."""
    if ra is None:
        return _scaled(cb, rb)
    if rb is None:
        return ca * ra
    return ca * ra + cb * rb


# -- arithmetic -------------------------------------------------------------------------------


def _add(a: float, b: float, da: Row, db: Row) -> tuple[float, Row]:
    return a + b, _combine(1.0, da, 1.0, db)


def _sub(a: float, b: float, da: Row, db: Row) -> tuple[float, Row]:
    return a - b, _combine(1.0, da, -1.0, db)


def _mul(a: float, b: float, da: Row, db: Row) -> tuple[float, Row]:
    return a * b, _combine(b, da, a, db)


def _div(a: float, b: float, da: Row, db: Row) -> tuple[float, Row]:
    v = a / b
    return v, _combine(1.0 / b, da, -v / b, db)


def _pow(a: float, b: float, da: Row, db: Row) -> tuple[float, Row]:
    v = a**b
    if isinstance(v, complex):
        raise NotDifferentiable(f"pow: {a!r} ** {b!r} is not a real number")
    ca = 0.0 if da is None else (0.0 if b == 0.0 else b * a ** (b - 1.0))
    if db is None:
        return v, _scaled(ca, da)
    if a > 0.0:
        cb = v * math.log(a)
    elif a == 0.0 and b > 0.0:
        cb = 0.0  # 0^b = 0 for every b > 0
    else:
        raise NotDifferentiable(f"pow: a varying exponent of the base {a!r} has no real derivative")
    return v, _combine(ca, da, cb, db)


def _mod(a: float, b: float, da: Row, db: Row) -> tuple[float, Row]:
    v = a % b
    quotient = float(round((a - v) / b))  # ⌊a/b⌋ as Python's a % b used it
    return v, _combine(1.0, da, -quotient, db)


def _floordiv(a: float, b: float, da: Row, db: Row) -> tuple[float, Row]:
    return a // b, None  # piecewise constant: 0 almost everywhere


_ARITHMETIC: dict[str, Callable[[float, float, Row, Row], tuple[float, Row]]] = {
    "add": _add,
    "sub": _sub,
    "mul": _mul,
    "div": _div,
    "pow": _pow,
    "mod": _mod,
    "floordiv": _floordiv,
}

_CONDITIONS: dict[str, Callable[..., bool]] = {
    "lt": lambda a, b: a < b,
    "le": lambda a, b: a <= b,
    "gt": lambda a, b: a > b,
    "ge": lambda a, b: a >= b,
    "eq": lambda a, b: a == b,
    "ne": lambda a, b: a != b,
    "and": lambda a, b: a and b,
    "or": lambda a, b: a or b,
    "not": lambda a: not a,
}


# -- ops functions ----------------------------------------------------------------------------


def _unary(
    value: Callable[[float], float], slope: Callable[[float, float], float]
) -> Callable[[list, list[Row]], tuple[float, Row]]:
    """A rule from the function and its derivative ``slope(x, value)``."""

    def rule(a: list, da: list[Row]) -> tuple[float, Row]:
        x = a[0]
        v = value(x)
        return v, None if da[0] is None else slope(x, v) * da[0]

    return rule


def _piecewise_constant(value: Callable[[float], float]) -> Callable[[list, list[Row]], tuple]:
    """A rule for a step function: its derivative is 0 almost everywhere (none at a jump)."""

    def rule(a: list, da: list[Row]) -> tuple[float, Row]:
        return value(a[0]), None

    return rule


def _needs(condition: bool, message: str) -> None:
    if not condition:
        raise NotDifferentiable(message)


def _sqrt_slope(x: float, v: float) -> float:
    _needs(v > 0.0, f"sqrt has no derivative at {x!r}")
    return 0.5 / v


def _log_slope(scale: float) -> Callable[[float, float], float]:
    def slope(x: float, v: float) -> float:
        _needs(x > 0.0, f"log has no derivative at {x!r}")
        return 1.0 / (x * scale)

    return slope


def _arcsine_slope(sign: float) -> Callable[[float, float], float]:
    def slope(x: float, v: float) -> float:
        _needs(abs(x) < 1.0, f"asin/acos have no derivative at {x!r}")
        return sign / math.sqrt(1.0 - x * x)

    return slope


def _sign(x: float, v: float) -> float:
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0


def _atan2(a: list, da: list[Row]) -> tuple[float, Row]:
    y, x = a
    r2 = x * x + y * y
    _needs(r2 > 0.0, "atan2 has no derivative at (0, 0)")
    return math.atan2(y, x), _combine(x / r2, da[0], -y / r2, da[1])


def _hypot(a: list, da: list[Row]) -> tuple[float, Row]:
    x, y = a
    v = math.hypot(x, y)
    if da[0] is None and da[1] is None:
        return v, None
    _needs(v > 0.0, "hypot has no derivative at (0, 0)")
    return v, _combine(x / v, da[0], y / v, da[1])


#: The derivative rule of each :mod:`blocks.engine.ops` function, by name.
CALL_RULES: dict[str, Callable[[list, list[Row]], tuple[float, Row]]] = {
    "sin": _unary(math.sin, lambda x, v: math.cos(x)),
    "cos": _unary(math.cos, lambda x, v: -math.sin(x)),
    "tan": _unary(math.tan, lambda x, v: 1.0 + v * v),
    "asin": _unary(math.asin, _arcsine_slope(1.0)),
    "acos": _unary(math.acos, _arcsine_slope(-1.0)),
    "atan": _unary(math.atan, lambda x, v: 1.0 / (1.0 + x * x)),
    "sinh": _unary(math.sinh, lambda x, v: math.cosh(x)),
    "cosh": _unary(math.cosh, lambda x, v: math.sinh(x)),
    "tanh": _unary(math.tanh, lambda x, v: 1.0 - v * v),
    "exp": _unary(math.exp, lambda x, v: v),
    "log": _unary(math.log, _log_slope(1.0)),
    "log10": _unary(math.log10, _log_slope(math.log(10.0))),
    "sqrt": _unary(math.sqrt, _sqrt_slope),
    "fabs": _unary(math.fabs, _sign),
    "floor": _piecewise_constant(floor_float),
    "ceil": _piecewise_constant(ceil_float),
    "atan2": _atan2,
    "hypot": _hypot,
}


# -- messages ---------------------------------------------------------------------------------


def _describe(node: Node) -> str:
    return f"the ops function {node.attr!r}" if node.op == "call" else f"the op {node.op!r}"


def _origin(program: Program, i: int, names: Sequence[str]) -> str:
    """Node i and which block (by name, else index) and stage recorded it."""
    if i < len(program.block_of) and program.block_of[i] >= 0:
        b = program.block_of[i]
        block = repr(names[b]) if b < len(names) else f"#{b}"
        return f"node {i}, block {block} in {program.stage_of[i]}()"
    return f"node {i}"
