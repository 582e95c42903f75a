"""Forward-mode sensitivities of a run: each tick program extended with its tangents.

For parameters p_0 .. p_(P−1), the tangent program of a tick computes what the
tick computes and, beside every float value v, the P derivatives ∂v/∂p_j. It is
an ordinary tick program over a longer state and value vector, so the engine's
generators compile it as they compile any trace (numba or Python), and the
derivatives are carried from tick to tick as states and held values are:

* flat state i has tangent states ``states·(1 + j) + i`` (one block of the state
  vector per parameter after the states themselves), held value i tangent values
  ``values·(1 + j) + i``; a recorder logs its components, then their derivatives
  with respect to p_0, then p_1, ...;
* a parameter enters the program as constants (the tick program's constant
  nodes: :class:`~blocks.engine.trace.lines.ConstantTable`); the derivative of
  each constant that depends on it is given (``constant_tangents``), so ∂/∂p is
  the derivative with respect to those constants;
* every other node's tangent comes from the derivative rules of
  :mod:`blocks.engine.trace.jacobian` (the ones the linearization uses), applied
  to traced values: the rules record the derivative instead of computing it.
  Array ops that only move or add elements (``item``, ``view``, ``concat``,
  ``transpose``, ``sum``, ``take``, and the bilinear ``matmul``) apply to the
  tangents as they apply to the values.

A value that does not depend on any parameter (the time, a trajectory of t, a
constant) has no tangent node; a tangent identically zero is written as 0. The
constants of the copied program that depend on no parameter are merged by value
(as a trace merges them); those that do, and their derivatives, stay nodes of
their own, so that the program's structure does not depend on their values and
one compiled program serves every point of a parameter study.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.trace.diagram_trace import DiagramTrace, TickProgram
from blocks.engine.trace.ir import Guard, Node
from blocks.engine.trace.jacobian import NoDerivativeRule, _scalar_rule
from blocks.engine.trace.tracer import (
    Recording,
    Traced,
    trace_concat,
    trace_item,
    trace_matmul,
    trace_sum,
    trace_take,
    trace_transpose,
    trace_view,
)

#: The derivatives of a tick program's constants: (program, node) -> one per parameter
#: (a float, an array of the constant's shape, or None where it does not depend on it).
ConstantTangents = Mapping[tuple[int, int], Sequence[Any]]


class TangentRow:
    """The derivatives of one traced value with respect to each parameter (None: zero).

    The row type of :mod:`blocks.engine.trace.jacobian`'s rules when they run on
    traced values: scaled (``row * c``), added and chosen (``where``) entry by entry.
    """

    __slots__ = ("entries",)

    def __init__(self, entries: Iterable[Any]) -> None:
        self.entries = tuple(entries)

    def __mul__(self, c: Any) -> TangentRow:
        if isinstance(c, float) and c == 1.0:
            return self
        if isinstance(c, float) and c == -1.0:
            return TangentRow(None if e is None else -e for e in self.entries)
        return TangentRow(None if e is None else e * c for e in self.entries)

    def __add__(self, other: TangentRow | None) -> TangentRow:
        if other is None:
            return self
        return TangentRow(_add(a, b) for a, b in zip(self.entries, other.entries, strict=True))

    @staticmethod
    def where(condition: Any, if_true: TangentRow | None, if_false: TangentRow | None) -> Any:
        """Per entry, the derivative of the branch the traced ``condition`` takes."""
        count = len((if_true or if_false).entries)  # type: ignore[union-attr]
        a = if_true.entries if if_true is not None else (None,) * count
        b = if_false.entries if if_false is not None else (None,) * count
        return row_of(
            None if x is None and y is None else ops.where(condition, _zero(x), _zero(y))
            for x, y in zip(a, b, strict=True)
        )


def row_of(entries: Iterable[Any]) -> TangentRow | None:
    """A row of these entries, None when every one is zero (None)."""
    row = TangentRow(entries)
    return None if all(e is None for e in row.entries) else row


def _add(a: Any, b: Any) -> Any:
    if a is None:
        return b
    if b is None:
        return a
    return a + b


def _zero(entry: Any) -> Any:
    return 0.0 if entry is None else entry


@dataclass(frozen=True)
class TangentLayout:
    """Where the tangents of the flat states and held values are in the longer vectors."""

    parameters: int
    states: int
    values: int

    def state(self, i: int, j: int) -> int:
        """The flat index of ∂(state i)/∂p_j."""
        return self.states * (1 + j) + i

    def value(self, i: int, j: int) -> int:
        """The flat index of ∂(value i)/∂p_j."""
        return self.values * (1 + j) + i


@dataclass
class TangentProgram:
    """A tick program extended with tangents, and where its constants come from.

    ``origins[node]`` says what each constant node of :attr:`tick`'s program holds:
    ``("value", i)`` the original program's constant i, ``("tangent", i, j)`` its
    derivative with respect to p_j, ``("literal",)`` a number of the rules (1.0, 0.5).
    """

    tick: TickProgram
    origins: dict[int, tuple] = field(default_factory=dict)


def tangent_trace(
    trace: DiagramTrace, parameters: int, constant_tangents: ConstantTangents
) -> tuple[DiagramTrace, list[TangentProgram]]:
    """The trace of a run that computes its tangents with respect to ``parameters`` parameters.

    Each program of ``trace`` is extended (:func:`tangent_program`); the state and
    value vectors grow by ``parameters`` copies of themselves (:class:`TangentLayout`).
    NoDerivativeRule names an op without a rule (and its block).
    """
    layout = TangentLayout(parameters, trace.state_count, trace.value_count)
    extended = [
        tangent_program(tick, p, layout, constant_tangents) for p, tick in enumerate(trace.programs)
    ]
    tangent_arrays = [
        (layout.state(lo, j), n) for j in range(parameters) for lo, n in trace.state_arrays
    ]
    out = replace(
        trace,
        programs=[e.tick for e in extended],
        value_widths=[*trace.value_widths, parameters * trace.value_count],
        state_widths=[*trace.state_widths, parameters * trace.state_count],
        state_arrays=[*trace.state_arrays, *tangent_arrays],
        continuous=None,
    )
    return out, extended


def tangent_program(
    tick: TickProgram, index: int, layout: TangentLayout, constant_tangents: ConstantTangents
) -> TangentProgram:
    """Program ``index`` of a trace with its tangents (see the module doc)."""
    source = tick.program
    rec = Recording()
    result = TangentProgram(TickProgram(active=tick.active, program=rec.program))
    values: list[Any] = [None] * len(source.nodes)  # the copy's nodes, as rules take them
    rows: list[TangentRow | None] = [None] * len(source.nodes)
    mapped: list[int] = [0] * len(source.nodes)
    rec.block, rec.stage = -1, "output"
    zero = rec.constant(0.0)
    result.origins[zero] = ("literal",)
    for i, node in enumerate(source.nodes):
        rec.block, rec.stage = source.block_of[i], source.stage_of[i]
        before = len(rec.program.nodes)
        try:
            mapped[i], values[i], rows[i] = _node(
                rec, node, i, index, values, rows, mapped, layout, constant_tangents, result
            )
        except NoDerivativeRule as exc:
            where = f"block #{source.block_of[i]} in {source.stage_of[i]}()"
            raise NoDerivativeRule(f"{exc} (node {i}, {where})") from None
        for n in range(before, len(rec.program.nodes)):
            if rec.program.nodes[n].op == "const" and n not in result.origins:
                result.origins[n] = ("literal",)
    new = result.tick

    def tangents_of(node: int, j: int) -> int:
        row = rows[node]
        entry = None if row is None else row.entries[j]
        if entry is None:
            shape = source.nodes[node].shape
            if not shape:
                return zero
            n = rec.array_constant(np.zeros(shape))
            result.origins[n] = ("literal",)
            return n
        return _float_node(rec, entry)

    rec.block, rec.stage = -1, "update" if any(s == "update" for s in source.stage_of) else "output"
    new.writes = [(v, mapped[n]) for v, n in tick.writes]
    new.writes += [
        (layout.value(v, j), tangents_of(n, j))
        for j in range(layout.parameters)
        for v, n in tick.writes
    ]
    new.records = [
        (r, [mapped[n] for n in nodes]
         + [tangents_of(n, j) for j in range(layout.parameters) for n in nodes])
        for r, nodes in tick.records
    ]  # fmt: skip
    new.state_writes = [(s, mapped[n]) for s, n in tick.state_writes]
    tangent_states = [
        (layout.state(s, j), tangents_of(n, j))
        for j in range(layout.parameters)
        for s, n in tick.state_writes
    ]
    new.state_writes += tangent_states
    new.new_states = [(b, [mapped[n] for n in nodes]) for b, nodes in tick.new_states]
    if tangent_states:
        new.new_states.append((-1, [n for _, n in tangent_states]))
    new.checked = [mapped[n] for n in tick.checked]
    new.checked += [n for _, n in new.writes[len(tick.writes) :]]
    new.checked += [n for _, n in tangent_states]
    rec.program.guards[:] = _guards(source.guards, mapped, rec.program.guards)
    return result


def _node(
    rec: Recording,
    node: Node,
    i: int,
    index: int,
    values: list,
    rows: list,
    mapped: list[int],
    layout: TangentLayout,
    constant_tangents: ConstantTangents,
    result: TangentProgram,
) -> tuple[int, Any, TangentRow | None]:
    """Node i copied into ``rec``: its index, its value as the rules take it, and its row."""
    op = node.op
    if op == "const":
        return _constant(rec, node, i, index, layout, constant_tangents, result)
    if op in ("time", "arg"):
        n = rec.add(op, (), node.attr, node.dtype, node.shape)
        return n, Traced(rec, n), None
    if op in ("state", "held"):
        n = rec.add(op, (), node.attr, node.dtype, node.shape)
        at = layout.state if op == "state" else layout.value
        row = TangentRow(
            Traced(rec, rec.add(op, (), at(node.attr, j), node.dtype, node.shape))
            for j in range(layout.parameters)
        )
        return n, Traced(rec, n), row
    if op in ("opaque", "part"):
        raise NoDerivativeRule("a block that is not traced (an opaque call) has no tangent")
    n = rec.add(op, tuple(mapped[a] for a in node.args), node.attr, node.dtype, node.shape)
    value = Traced(rec, n)
    if node.dtype != "f":
        return n, value, None  # a condition or an index: piecewise constant
    a = [values[j] for j in node.args]
    da = [rows[j] for j in node.args]
    if all(r is None for r in da):
        return n, value, None
    if op in _LINEAR_ARRAY_OPS:
        return n, value, _LINEAR_ARRAY_OPS[op](node, a, da)
    return n, value, _scalar_rule(node, a, da)[1]


def _constant(
    rec: Recording,
    node: Node,
    i: int,
    index: int,
    layout: TangentLayout,
    constant_tangents: ConstantTangents,
    result: TangentProgram,
) -> tuple[int, Any, TangentRow | None]:
    """A constant: merged by value if no parameter moves it, else a node of its own with the
    nodes of its derivatives."""
    derivatives = constant_tangents.get((index, i))
    if derivatives is None or all(d is None for d in derivatives):
        n = rec.add("const", (), node.attr, node.dtype, node.shape)
        result.origins.setdefault(n, ("value", i))
        value = Traced(rec, n) if node.shape else float(node.attr)
        return n, value, None
    n = rec.add("const", (), node.attr, node.dtype, node.shape, unique=True)
    result.origins[n] = ("value", i)
    entries = []
    for j, d in enumerate(derivatives):
        if d is None:
            entries.append(None)
            continue
        attr = np.asarray(d, dtype=float).reshape(node.shape) if node.shape else float(d)
        t = rec.add("const", (), attr, "f", node.shape, unique=True)
        result.origins[t] = ("tangent", i, j)
        entries.append(Traced(rec, t))
    return n, Traced(rec, n), row_of(entries)


def _float_node(rec: Recording, value: Any) -> int:
    if isinstance(value, Traced):
        return value.index if value.dtype == "f" else rec.add("b2f", (value.index,), None, "f")
    return rec.constant(value)


def _guards(original: list[Guard], mapped: list[int], recorded: list[Guard]) -> list[Guard]:
    """The original guards (on the copied nodes) first, then those the rules added, once each."""
    out: list[Guard] = []
    seen: set[tuple[int, str]] = set()
    for g in [Guard(mapped[g.node], g.block, g.stage, g.kind) for g in original] + recorded:
        if (g.node, g.kind) not in seen:
            seen.add((g.node, g.kind))
            out.append(g)
    return out


# -- the array ops that move or add elements: the same op on the tangents -----------------------


def _per_entry(da: list[TangentRow | None], fn: Any) -> TangentRow | None:
    count = len(next(r for r in da if r is not None).entries)
    return row_of(fn([None if r is None else r.entries[j] for r in da]) for j in range(count))


def _item(node: Node, a: list, da: list) -> TangentRow | None:
    return _per_entry(da, lambda e: None if e[0] is None else trace_item(e[0], node.attr))


def _view(node: Node, a: list, da: list) -> TangentRow | None:
    offset, stride = node.attr
    return _per_entry(
        da, lambda e: None if e[0] is None else trace_view(e[0], offset, stride, node.shape)
    )


def _transpose(node: Node, a: list, da: list) -> TangentRow | None:
    return _per_entry(da, lambda e: None if e[0] is None else trace_transpose(e[0]))


def _concat(node: Node, a: list, da: list) -> TangentRow | None:
    def parts(e: list) -> Any:
        if all(x is None for x in e):
            return None
        return trace_concat(
            [x if x is not None else _zeros_like(v) for x, v in zip(e, a, strict=True)]
        )

    return _per_entry(da, parts)


def _zeros_like(value: Any) -> Any:
    shape = value.shape if isinstance(value, Traced) else ()
    return np.zeros(shape) if shape else 0.0


def _matmul(node: Node, a: list, da: list) -> TangentRow | None:
    left, right = a

    def product(e: list) -> Any:
        terms = []
        if e[0] is not None:
            terms.append(trace_matmul(e[0], right))
        if e[1] is not None:
            terms.append(trace_matmul(left, e[1]))
        return None if not terms else terms[0] if len(terms) == 1 else terms[0] + terms[1]

    return _per_entry(da, product)


def _sum(node: Node, a: list, da: list) -> TangentRow | None:
    def total(e: list) -> Any:
        if len(e) == 1:
            return None if e[0] is None else trace_sum(e[0])
        start, vector = e
        if vector is None:
            return start
        return trace_sum(vector) if start is None else trace_sum(vector, start)

    return _per_entry(da, total)


def _take(node: Node, a: list, da: list) -> TangentRow | None:
    indices = tuple(a[1:])
    return _per_entry(da, lambda e: None if e[0] is None else trace_take(e[0], indices, node.attr))


_LINEAR_ARRAY_OPS = {
    "item": _item,
    "view": _view,
    "transpose": _transpose,
    "concat": _concat,
    "matmul": _matmul,
    "sum": _sum,
    "take": _take,
}
