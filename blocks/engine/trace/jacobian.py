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

An array node's value is a numpy vector of its elements (row-major) and its row
a matrix, one row per element. Element-wise ops apply the scalar rules element
by element; ``item``, ``view``, ``concat`` and ``transpose`` select rows; a
matrix product and a ``sum`` are linear in each argument (d(a·b) = da·b + a·db);
``search`` gives an index (no derivative: the segment is piecewise constant)
and ``take`` the row of the element it picks, so a table lookup
``v[i] + s[i]·(x − b[i])`` has the derivative of its segment, s[i]·x'.

An op or ops function without a rule (an opaque call, a function added to ops
later) raises :class:`NoDerivativeRule` naming it, and a point where a rule is
undefined (√ at 0, log at 0) :class:`NotDifferentiable`: the analyses then fall
back to finite differences and say why.

The scalar rules are written once, with arithmetic and :mod:`blocks.engine.ops`,
as a block is: on floats and numpy rows they compute the derivative here, and on
traced values and rows of traced values they record it, which is how
:mod:`blocks.engine.trace.tangent` builds the tangent program of a whole run from
the same rules. A row is always the left operand of a product (``row * c``), so
that a row type of traced values decides how it is scaled; a branch on a value
is ``ops.where``, and a condition a rule needs (√ of a positive number) is
checked where the value is known (a traced one leaves it to the run: the
derivative is not finite there, and the run's finite check stops it).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.trace.ir import Node, Program, is_member_constant
from blocks.engine.trace.tracer import Traced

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
            shapes = [nodes[j].shape for j in node.args]
            values[i], rows[i] = _step(
                node, values, rows, seeds, n_cols, t, states, held, args, shapes
            )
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
    shapes: list[tuple[int, ...]],
) -> tuple[float | bool, Row]:
    """The value and row of one node from those of its arguments (of these ``shapes``)."""
    op = node.op
    if op == "const":
        if is_member_constant(node.attr, node.shape):
            raise JacobianError("a constant with one value per member: differentiate one run")
        if node.shape:
            return np.ascontiguousarray(node.attr, dtype=float).reshape(-1), None
        return float(node.attr), None
    if op == "time":
        return float(t), None
    if op == "state" and node.shape:
        return _state_array(node, seeds, n_cols, states)
    if node.shape or any(isinstance(values[j], np.ndarray) for j in node.args):
        return _array_step(node, values, rows, n_cols, shapes)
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
    return _scalar_rule(node, a, da)


def _scalar_rule(node: Node, a: list, da: list[Row]) -> tuple[float | bool, Row]:
    """The value and row of a scalar op from its arguments' values ``a`` and rows ``da``."""
    op = node.op
    if op in _CONDITIONS:
        return _CONDITIONS[op](*a), None
    if op == "b2f":
        return (1.0 if a[0] else 0.0), None
    if op == "select":
        return ops.where(a[0], a[1], a[2]), chosen_row(a[0], da[1], da[2])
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


# -- arrays -----------------------------------------------------------------------------------


def _state_array(node: Node, seeds: Seeds, n_cols: int, states: Sequence[float]) -> tuple:
    """A state kept as one array: its elements, and a row per element for the seeded ones."""
    first = node.attr
    value = np.array(states[first : first + node.size], dtype=float)
    row = None
    for e in range(node.size):
        column = seeds.column("state", first + e)
        if column is not None:
            if row is None:
                row = np.zeros((node.size, n_cols))
            row[e, column] = 1.0
    return value, row


def _element(value: Any, row: Row, e: int) -> tuple[Any, Row]:
    """Element e of an argument (a scalar repeats) and its row."""
    if isinstance(value, np.ndarray):
        item = value[e]
        item = bool(item) if value.dtype == bool else float(item)
        return item, None if row is None else row[e]
    return value, row


def _stack(parts: list[Row], n_cols: int) -> Row:
    """Rows of elements as one matrix (None when all are zero)."""
    if all(r is None for r in parts):
        return None
    return np.stack([np.zeros(n_cols) if r is None else r for r in parts])


def _array_step(
    node: Node, values: list, rows: list[Row], n_cols: int, shapes: list[tuple[int, ...]]
) -> tuple[Any, Row]:
    """The value and rows of an array op (or of a scalar op with array arguments)."""
    op = node.op
    a = [values[j] for j in node.args]
    da = [rows[j] for j in node.args]
    if op == "item":
        return _element(a[0], da[0], node.attr)
    if op == "view":
        offset, stride = node.attr
        index = offset + stride * np.arange(node.size)
        return a[0][index], None if da[0] is None else da[0][index]
    if op == "concat":
        parts = [np.atleast_1d(np.asarray(v, dtype=float)) for v in a]
        part_rows: list[Row] = []
        for v, r in zip(a, da, strict=True):
            if isinstance(v, np.ndarray):
                part_rows += [None if r is None else r[e] for e in range(v.size)]
            else:
                part_rows.append(r)
        return np.concatenate(parts), _stack(part_rows, n_cols)
    if op == "transpose":
        cols, rows_ = node.shape
        index = np.arange(node.size).reshape(rows_, cols).T.reshape(-1)
        return a[0][index], None if da[0] is None else da[0][index]
    if op == "matmul":
        return _matmul(node, a, da, n_cols, shapes)
    if op == "sum":
        return _sum(a, da)
    if op == "search":
        b, x = a
        return bisect.bisect_right(b.tolist(), x, 1, b.size) - 1, None
    if op == "take":
        return _take(node, a, da, shapes[0])
    if op == "any":
        return bool(np.any(a[0])), None
    # element-wise: the scalar rule, element by element
    out, out_rows = [], []
    for e in range(node.size):
        args = [_element(v, r, e) for v, r in zip(a, da, strict=True)]
        value, row = _scalar_rule(node, [v for v, _ in args], [r for _, r in args])
        out.append(value)
        out_rows.append(row)
    dtype = bool if node.dtype == "b" else float
    return np.array(out, dtype=dtype), _stack(out_rows, n_cols)


def _dims(shape: tuple[int, ...], left: bool) -> tuple[int, int]:
    if len(shape) == 2:
        return shape
    return (1, shape[0]) if left else (shape[0], 1)


def _matmul(
    node: Node, a: list, da: list[Row], n_cols: int, shapes: list[tuple[int, ...]]
) -> tuple[Any, Row]:
    """a @ b, each entry summed left to right (as the generated code), and its rows."""
    (ra, rb), (dra, drb) = a, da
    rows_a, inner = _dims(shapes[0], True)
    _, cols = _dims(shapes[1], False)
    A = ra.reshape(rows_a, inner)
    B = rb.reshape(inner, cols)
    acc = A[:, 0:1] * B[0:1, :]
    for k in range(1, inner):
        acc = acc + A[:, k : k + 1] * B[k : k + 1, :]
    value = acc.reshape(-1)
    row = None
    if dra is not None:
        row = np.einsum("ikc,kj->ijc", dra.reshape(rows_a, inner, n_cols), B)
    if drb is not None:
        term = np.einsum("ik,kjc->ijc", A, drb.reshape(inner, cols, n_cols))
        row = term if row is None else row + term
    if not node.shape:
        return float(value[0]), None if row is None else row.reshape(n_cols)
    return value, None if row is None else row.reshape(node.size, n_cols)


def _sum(a: list, da: list[Row]) -> tuple[float, Row]:
    """start + v[0] + v[1] + ... (v[0] + ... without a start), left to right."""
    if len(a) == 2:
        start, v = a
        d_start, dv = da
        total = float(np.add.accumulate(np.concatenate(([start], v)))[-1])
    else:
        (v,), (dv,) = a, da
        d_start = None
        total = float(np.add.accumulate(v)[-1])
    row = None if dv is None else dv.sum(axis=0)
    if d_start is not None:
        row = d_start if row is None else row + d_start
    return total, row


def _take(node: Node, a: list, da: list[Row], dims: tuple[int, ...]) -> tuple[float, Row]:
    """The element a[i + offset (, j + offset)] of an array of shape ``dims``, and its row."""
    table, *indices = a
    flat = 0
    for i, o, n in zip(indices, node.attr, dims, strict=True):
        flat = flat * n + (int(i) + o)
    return _element(table, da[0], flat)


# -- rows -------------------------------------------------------------------------------------


def _scaled(c: float, r: Row) -> Row:
    return None if r is None else r * c


def _combine(ca: float, ra: Row, cb: float, rb: Row) -> Row:
    """ca·ra + cb·rb, None when both rows are zero."""
    if ra is None:
        return _scaled(cb, rb)
    if rb is None:
        return ra * ca
    return ra * ca + rb * cb


def chosen_row(condition: Any, if_true: Row, if_false: Row) -> Row:
    """The row of the branch a ``select`` takes: by the condition's value, or, for a traced
    condition, chosen by the program (the row type's ``where``)."""
    if not isinstance(condition, Traced):
        return if_true if condition else if_false
    if if_true is None and if_false is None:
        return None
    kind = type(if_true if if_true is not None else if_false)
    return kind.where(condition, if_true, if_false)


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
    ca = 0.0 if da is None else _base_slope(a, b)
    if db is None:
        return v, _scaled(ca, da)
    if isinstance(a, Traced):  # recorded: 0 where a = 0 (0^b = 0 for b > 0), NaN below 0
        positive = ops.where(a > 0.0, a, 1.0)
        cb = ops.where(a > 0.0, v * ops.log(positive), ops.where(a == 0.0, 0.0, math.nan))
    elif a > 0.0:
        cb = v * math.log(a)
    elif a == 0.0 and b > 0.0:
        cb = 0.0  # 0^b = 0 for every b > 0
    else:
        raise NotDifferentiable(f"pow: a varying exponent of the base {a!r} has no real derivative")
    return v, _combine(ca, da, cb, db)


def _base_slope(a: Any, b: Any) -> Any:
    """d(a^b)/da = b·a^(b−1), 0 for b = 0 (a^0 is 1 everywhere)."""
    if isinstance(b, Traced):
        return ops.where(b == 0.0, 0.0, b * a ** (b - 1.0))
    return 0.0 if b == 0.0 else b * a ** (b - 1.0)


def _mod(a: float, b: float, da: Row, db: Row) -> tuple[float, Row]:
    v = a % b
    quotient = (a - v) / b  # ⌊a/b⌋ as Python's a % b used it, to the nearest whole number
    traced = isinstance(quotient, Traced)
    quotient = ops.floor(quotient + 0.5) if traced else float(round(quotient))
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
        return v, None if da[0] is None else da[0] * slope(x, v)

    return rule


def _piecewise_constant(value: Callable[[float], float]) -> Callable[[list, list[Row]], tuple]:
    """A rule for a step function: its derivative is 0 almost everywhere (none at a jump)."""

    def rule(a: list, da: list[Row]) -> tuple[float, Row]:
        return value(a[0]), None

    return rule


def _needs(condition: Any, message: str) -> None:
    if isinstance(condition, Traced):
        return  # not known until the run: a derivative that is not finite stops it there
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
        return sign / ops.sqrt(1.0 - x * x)

    return slope


def _sign(x: float, v: float) -> float:
    return ops.where(x > 0.0, 1.0, ops.where(x < 0.0, -1.0, 0.0))


def _atan2(a: list, da: list[Row]) -> tuple[float, Row]:
    y, x = a
    r2 = x * x + y * y
    _needs(r2 > 0.0, "atan2 has no derivative at (0, 0)")
    return ops.atan2(y, x), _combine(x / r2, da[0], -y / r2, da[1])


def _hypot(a: list, da: list[Row]) -> tuple[float, Row]:
    x, y = a
    v = ops.hypot(x, y)
    if da[0] is None and da[1] is None:
        return v, None
    _needs(v > 0.0, "hypot has no derivative at (0, 0)")
    return v, _combine(x / v, da[0], y / v, da[1])


#: The derivative rule of each :mod:`blocks.engine.ops` function, by name.
CALL_RULES: dict[str, Callable[[list, list[Row]], tuple[float, Row]]] = {
    "sin": _unary(ops.sin, lambda x, v: ops.cos(x)),
    "cos": _unary(ops.cos, lambda x, v: -ops.sin(x)),
    "tan": _unary(ops.tan, lambda x, v: 1.0 + v * v),
    "asin": _unary(ops.asin, _arcsine_slope(1.0)),
    "acos": _unary(ops.acos, _arcsine_slope(-1.0)),
    "atan": _unary(ops.atan, lambda x, v: 1.0 / (1.0 + x * x)),
    "sinh": _unary(ops.sinh, lambda x, v: ops.cosh(x)),
    "cosh": _unary(ops.cosh, lambda x, v: ops.sinh(x)),
    "tanh": _unary(ops.tanh, lambda x, v: 1.0 - v * v),
    "exp": _unary(ops.exp, lambda x, v: v),
    "log": _unary(ops.log, _log_slope(1.0)),
    "log10": _unary(ops.log10, _log_slope(math.log(10.0))),
    "sqrt": _unary(ops.sqrt, _sqrt_slope),
    "fabs": _unary(ops.fabs, _sign),
    "floor": _piecewise_constant(ops.floor),
    "ceil": _piecewise_constant(ops.ceil),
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
