"""The body of one tick program as lines of source, shared by the Python and numba generators.

Names are made up here and nowhere else: ``t`` the time, ``x<i>`` the flat
state, ``xa<i>`` a state kept as one array (from flat index i on), ``v<j>``
the held values, ``a<i>`` an argument (the event flags of the continuous
part), ``c<i>``/``p<i>`` a shared/per-member constant, ``ca<j>``/``pa<j>`` a
shared/per-member constant array, ``n<p>_<i>`` the value of node i of program
p. No text of a diagram file reaches a generated line: constants are passed
in tables (:class:`ConstantTable`) and functions are named from the fixed list
of :mod:`blocks.engine.ops`. Array nodes are written by
:mod:`blocks.engine.trace.array_lines` (the Dialect's ``arrays``).

A tick runs its nodes, logs its recorder rows, evaluates its guards, then
checks that every output and new state is finite. On a fault it writes this
tick's outputs back (so the fault can be named from them) but keeps the states
of the start of the tick; otherwise it writes the outputs and commits the states.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from blocks.engine.trace.array_lines import ArrayLines, ArrayRef, NumbaLines
from blocks.engine.trace.diagram_trace import DiagramTrace, TickProgram
from blocks.engine.trace.ir import ARITHMETIC, COMPARISONS, Node, is_member_constant

#: Python's infix operator of each binary op (numba compiles the same text).
PYTHON_INFIX = {
    "add": "+",
    "sub": "-",
    "mul": "*",
    "div": "/",
    "pow": "**",
    "mod": "%",
    "floordiv": "//",
    "lt": "<",
    "le": "<=",
    "gt": ">",
    "ge": ">=",
    "eq": "==",
    "ne": "!=",
    "and": "&",
    "or": "|",
}


@dataclass
class ConstantTable:
    """Every constant of a trace, numbered: shared ones (floats) and per-member ones (arrays),
    and the constant arrays (tables, matrices), shared or per member.

    The generated code reads ``shared[i]`` and ``member[m, i]``; a constant array
    follows the scalars in the same table, flat (:meth:`packed_shared`,
    :meth:`packed_member`). Two traces with the same structure and other values
    share generated code.
    """

    shared: list[float] = field(default_factory=list)
    member: list[Any] = field(default_factory=list)
    names: dict[tuple[int, int], str] = field(default_factory=dict)  # (program, node) -> name
    #: Shared constant arrays, and per-member ones (members × elements), flat.
    arrays: list[np.ndarray] = field(default_factory=list)
    member_arrays: list[np.ndarray] = field(default_factory=list)
    #: (program, node) -> (``ca<j>`` or ``pa<j>``, j) of each constant array.
    array_names: dict[tuple[int, int], tuple[str, int]] = field(default_factory=dict)
    #: id of each array numbered -> its name (the nodes hold the arrays, so ids stay theirs).
    _seen: dict[int, tuple[str, int]] = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, trace: DiagramTrace) -> ConstantTable:
        table = cls()
        for p, tick in enumerate(trace.programs):
            for i, node in enumerate(tick.program.nodes):
                if node.op != "const":
                    continue
                if node.shape:
                    table._add_array(p, i, node)
                elif is_member_constant(node.attr):
                    table.names[(p, i)] = f"p{len(table.member)}"
                    table.member.append(node.attr)
                else:
                    table.names[(p, i)] = f"c{len(table.shared)}"
                    table.shared.append(float(node.attr))
        return table

    def _add_array(self, p: int, i: int, node: Node) -> None:
        """Number a constant array; the same array in several programs is one entry."""
        seen = self._seen.get(id(node.attr))
        if seen is not None:
            self.array_names[(p, i)] = seen
            return
        if is_member_constant(node.attr, node.shape):
            j = len(self.member_arrays)
            self.member_arrays.append(node.attr.reshape(node.attr.shape[0], -1))
            self.array_names[(p, i)] = (f"pa{j}", j)
        else:
            j = len(self.arrays)
            self.arrays.append(np.ascontiguousarray(node.attr, dtype=float).reshape(-1))
            self.array_names[(p, i)] = (f"ca{j}", j)
        self._seen[id(node.attr)] = self.array_names[(p, i)]

    def array_offset(self, name: str, j: int) -> int:
        """Where constant array ``ca<j>`` (``pa<j>``) starts in the packed shared (member) table."""
        if name.startswith("pa"):
            return len(self.member) + sum(a.shape[1] for a in self.member_arrays[:j])
        return len(self.shared) + sum(a.size for a in self.arrays[:j])

    def packed_shared(self) -> np.ndarray:
        """The shared constants then the shared arrays' elements, one float64 vector."""
        return np.concatenate([np.asarray(self.shared, dtype=np.float64), *self.arrays])

    def packed_member(self, members: int) -> np.ndarray:
        """Per member (rows): its scalar constants then its arrays' elements."""
        columns = [np.asarray(c, dtype=np.float64).reshape(-1, 1) for c in self.member]
        columns += [np.asarray(a, dtype=np.float64) for a in self.member_arrays]
        if not columns:
            return np.zeros((members, 0))
        return np.ascontiguousarray(np.concatenate(columns, axis=1))

    def array_bindings(self, shared: str, member: str) -> list[str]:
        """Lines that name each constant array as a slice of the packed tables.

        ``shared``/``member`` are the texts of a table with ``{0}:{1}`` for the slice
        (``"C[{0}:{1}]"``, ``"P[m, {0}:{1}]"``).
        """
        lines = []
        for j, a in enumerate(self.arrays):
            lo = self.array_offset("ca", j)
            lines.append(f"ca{j} = {shared.format(lo, lo + a.size)}")
        for j, a in enumerate(self.member_arrays):
            lo = self.array_offset("pa", j)
            lines.append(f"pa{j} = {member.format(lo, lo + a.shape[1])}")
        return lines


def _python_assign(name: str, dtype: str, expression: str) -> str:
    return f"{name} = {expression}"


def _same_name(name: str) -> str:
    return name


@dataclass
class Dialect:
    """What differs between the generated Python, numba and C sources."""

    call: Callable[[str, list[str]], str]  # ops function name, argument names -> expression
    record: Callable[[int, list[str]], list[str]]  # recorder index, component names -> lines
    divide_guards: bool  # whether division by zero is a guard (numba: Python would raise)
    track_block: bool  # whether to keep ``at`` = the block computing (Python: names exceptions)
    #: How operators are written (default: Python's).
    syntax: Syntax = field(default_factory=lambda: PYTHON_SYNTAX)
    #: How the body reads a leaf named ``c<i>``, ``x<i>``, ``v<j>`` or ``a<i>`` (C: ``X[i]``).
    leaf: Callable[[str], str] = _same_name
    #: The line that gives node ``name`` (dtype ``"f"`` or ``"b"``) its value.
    assign: Callable[[str, str, str], str] = _python_assign
    #: Writes the array nodes: an :class:`~.array_lines.ArrayLines` class (numba's loops by
    #: default), made fresh for each program.
    arrays: type[ArrayLines] = NumbaLines


def live_nodes(tick: TickProgram, divide_guards: bool) -> list[bool]:
    """Which nodes the tick needs: those its writes, records, states and guards read."""
    nodes = tick.program.nodes
    live = [False] * len(nodes)
    roots = [n for _, n in tick.writes] + [n for _, ns in tick.records for n in ns]
    roots += [n for _, ns in tick.new_states for n in ns]
    roots += [g.node for g in tick.program.guards if divide_guards or g.kind != "divide"]
    roots += [i for i, node in enumerate(nodes) if node.op in ("opaque", "part")]
    stack = list(roots)
    while stack:
        i = stack.pop()
        if live[i]:
            continue
        live[i] = True
        stack.extend(nodes[i].args)
    return live


@dataclass
class TickSource:
    """One tick program as source: its body, the names of its guard conditions and of
    the values its finite check sums, and the assignments that write its outputs and
    commit its new states."""

    body: list[str]
    guards: list[str]
    checked: list[str]
    writes: list[str]
    commits: list[tuple[int, str]]  # (flat state index, name of its new value)
    #: (flat value index, name of its new value), in the order of ``writes``.
    write_pairs: list[tuple[int, str]] = field(default_factory=list)
    #: The new states kept as arrays: (first flat state index, where the new value is).
    array_commits: list[tuple[int, ArrayRef]] = field(default_factory=list)
    #: The array values the finite check covers (new array states), in ``tick.checked`` order.
    checked_arrays: list[ArrayRef] = field(default_factory=list)
    #: Scratch elements the program's array buffers take (C).
    scratch: int = 0


def tick_lines(
    tick: TickProgram, index: int, constants: ConstantTable, dialect: Dialect, opaque_call: Any
) -> TickSource:
    """Program ``index`` of a trace as :class:`TickSource`.

    ``opaque_call(node_index, node, argument names)`` gives the lines of an opaque
    block call (Python only).
    """
    nodes = tick.program.nodes
    live = live_nodes(tick, dialect.divide_guards)
    prefix = f"n{index}_"
    names: dict[int, str] = {}
    refs: dict[int, ArrayRef] = {}  # the array nodes'
    arrays = array_writer(dialect)
    body: list[str] = []
    at = None
    records_at = next((i for i, stage in enumerate(tick.program.stage_of) if stage == "update"),
                      len(nodes))  # fmt: skip
    for i, node in enumerate(nodes):
        if i == records_at:  # the recorders log after every output, before any update
            body += _records(tick, names, dialect)
        if not live[i]:
            continue
        if node.op == "const" and node.shape:
            table, j = constants.array_names[(index, i)]
            refs[i] = arrays.constant(table, constants.array_offset(table, j), node.size)
            continue
        if node.op == "const":
            names[i] = dialect.leaf(constants.names[(index, i)])
            continue
        if node.op == "time":
            names[i] = "t"
            continue
        if node.op == "state" and node.shape:
            refs[i] = arrays.state(node.attr, node.size)
            continue
        if node.op == "state":
            names[i] = dialect.leaf(f"x{node.attr}")
            continue
        if node.op == "held":
            names[i] = dialect.leaf(f"v{node.attr}")
            continue
        if node.op == "arg":  # an argument of a function other than the tick (an event flag)
            names[i] = dialect.leaf(f"a{node.attr}")
            continue
        if dialect.track_block:
            where = (tick.program.block_of[i], tick.program.stage_of[i])
            if where != at:
                at = where
                body.append(f"at = {2 * where[0] + (where[1] == 'update')}")
        names[i] = f"{prefix}{i}"
        if node.op == "part":
            continue  # assigned by its opaque call's unpacking
        if node.shape or any(a in refs for a in node.args):
            operands = [refs[a] if a in refs else names[a] for a in node.args]
            shapes = [nodes[a].shape for a in node.args]
            lines, result = arrays.node(node, names[i], operands, shapes)
            body += lines
            if isinstance(result, ArrayRef):
                refs[i] = result
                del names[i]
            else:
                names[i] = result
            continue
        args = [names[a] for a in node.args]
        if node.op == "opaque":
            body += opaque_call(i, node, args, names)
            continue
        body += node_lines(f"{prefix}{i}", node, args, dialect)
    if records_at == len(nodes):
        body += _records(tick, names, dialect)
    faults = [
        names[g.node] for g in tick.program.guards if dialect.divide_guards or g.kind != "divide"
    ]
    checked = [names[n] for n in tick.checked if n not in refs]
    checked_arrays = [refs[n] for n in tick.checked if n in refs]
    # One simultaneous assignment each: a new value may be another's old one (x1 = x0).
    writes = _simultaneous([f"v{j}" for j, _ in tick.writes], [names[n] for _, n in tick.writes])
    commits = [(i, names[n]) for i, n in tick.state_writes if n not in refs]
    array_commits = [(i, refs[n]) for i, n in tick.state_writes if n in refs]
    pairs = [(j, names[n]) for j, n in tick.writes]
    return TickSource(body, faults, checked, writes, commits, pairs, array_commits,
                      checked_arrays, arrays.scratch)  # fmt: skip


def array_writer(dialect: Dialect, kind: type[ArrayLines] | None = None) -> ArrayLines:
    """A fresh writer of one program's array nodes in ``dialect``: its ``arrays`` class, or
    ``kind``."""
    return (kind or dialect.arrays)(lambda n, a: _expression(n, a, dialect), dialect.assign)


def node_lines(name: str, node: Node, args: list[str], dialect: Dialect) -> list[str]:
    """The lines that give ``name`` the value of the computed ``node`` of arguments ``args``.

    The one place a node becomes source: the tick programs and the block programs of
    the compiled engine (:mod:`.block_programs`) both call it.
    """
    return [dialect.assign(name, node.dtype, _expression(node, args, dialect))]


def _records(tick: TickProgram, names: dict[int, str], dialect: Dialect) -> list[str]:
    lines = []
    for recorder, comps in tick.records:
        lines += dialect.record(recorder, [names[n] for n in comps])
    return lines


def _simultaneous(targets: list[str], values: list[str]) -> list[str]:
    if not targets:
        return []
    return [f"{', '.join(targets)}, = {', '.join(values)},"]


def simultaneous_commit(
    commits: list[tuple[int, str]], array_commits: list[tuple[int, ArrayRef]] = ()
) -> list[str]:
    """The new states assigned all at once (``x<i>`` targets, ``xa<i>`` for arrays).

    A new array state is its buffer (a fresh array every tick), or a copy of a view.
    """
    targets = [f"x{i}" for i, _ in commits] + [f"xa{i}" for i, _ in array_commits]
    values = [name for _, name in commits]
    values += [ref.base if ref.whole else f"{ref.numpy()}.copy()" for _, ref in array_commits]
    return _simultaneous(targets, values)


def array_state_ranges(trace: Any) -> list[tuple[int, int]]:
    """(first flat index, size) of each state the programs keep as one array."""
    return list(getattr(trace, "state_arrays", []) or [])


@dataclass(frozen=True)
class Syntax:
    """How a language writes the IR's operators: infix symbols, and templates of the rest.

    ``calls`` are binary ops written as a function call (C has no ``**`` and
    Python's ``%`` and ``//`` need functions of their own); each template takes
    the argument names in order.
    """

    infix: dict[str, str]
    calls: dict[str, str] = field(default_factory=dict)
    negate: str = "-{0}"
    invert: str = "not {0}"
    to_float: str = "1.0 if {0} else 0.0"
    select: str = "{1} if {0} else {2}"


#: Python's (and numba's) syntax.
PYTHON_SYNTAX = Syntax(PYTHON_INFIX)


def _expression(node: Node, args: list[str], dialect: Dialect) -> str:
    op, syntax = node.op, dialect.syntax
    if op in syntax.calls:
        return f"{syntax.calls[op]}({', '.join(args)})"
    if op in ARITHMETIC or op in COMPARISONS or op in ("and", "or"):
        return f"{args[0]} {syntax.infix[op]} {args[1]}"
    templates = {"neg": syntax.negate, "not": syntax.invert, "b2f": syntax.to_float}
    if op in templates:
        return templates[op].format(*args)
    if op == "select":
        return syntax.select.format(*args)
    if op == "call":
        return dialect.call(node.attr, args)
    raise ValueError(f"no source for the op {op!r}")
