"""The tick programs of a trace cut into block programs: the part each block recorded.

A tick program is one list of nodes for all the blocks that hit at a tick; each
node was recorded by one block in one stage (``output`` or ``update``). Cut
along those lines, a tick is a sequence of *block programs*, one per block and
stage, in the order they were traced. The compiled engine writes a block
program either as a function of its structure alone,

    def block(t, F, C, I, o):       # -> (the sum of its checked values, whether a guard held)

where ``F`` is the member's *frame* (:class:`Frame`, one float64 array holding
every value of the run: states, new states, held outputs, constants, scratch),
``C`` the constant arrays all members share (tables, matrices) and ``I[o],
I[o + 1], ...`` the positions of what this instance reads and writes — so that a
thousand gains of other values and other wiring are one function called with a
thousand index rows — or inline, with its positions written out, among the other
block programs of a chunk of straight-line code (:meth:`TickCut.inline`).

An array value (a delay line, a table: :mod:`blocks.engine.arrays`) is a run of
consecutive positions of the frame or of ``C``, and its nodes are loops over it
(:mod:`.array_lines`); a function of its own reaches it through a pointer to its
first element (``shift(F, I[o + k])``).

Either way the order and the bits are the tick program's: every node is
computed by the same line (:func:`~.lines.node_lines`) from the same values, in
the order the blocks were traced. A block's outputs go into the frame as it
runs (a later block reads them there), its new states into the frame's
new-state part (committed at the end of the tick, when no guard held and every
value was finite, as the tick program does), and a value that is neither an
output nor a state but that a later block shares (an equal operation recorded
once) into the scratch part. A held value that the tick overwrites before a
later block reads it (a pass-through of a value held from the last tick) is
copied to the scratch part when the tick starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from blocks.engine.trace.array_lines import ArrayRef, NumbaLines, numba_finite_lines
from blocks.engine.trace.diagram_trace import DiagramTrace, Layout, TickProgram
from blocks.engine.trace.ir import Guard
from blocks.engine.trace.lines import ConstantTable, Dialect, array_writer, live_nodes, node_lines

#: The leaves of a program: values a block program reads rather than computes.
_LEAVES = ("const", "time", "state", "held", "arg")

#: The values summed per line of a finite check.
_CHUNK = 50

#: The parameters of a block program's function: the time, the frame, the shared constant
#: arrays, the index table and the offset of this call's index row.
ARGUMENTS = "t, F, C, I, o"

#: Where a value a block program reads or writes lives: the frame (``"F"``) or the shared
#: constant arrays (``"C"``), and its position there.
Place = tuple[str, int]


@dataclass(frozen=True)
class Frame:
    """Where the values of one member's run live in its frame (a float64 array).

    In order: the flat states (``state_count`` of them, from 0), the new states
    of the tick (``new_states_at``), the held outputs (``values_at``), the shared
    scalar constants (``shared_at``), the member's own constants, scalars then
    arrays (``member_at``), and the scratch values of the tick (``scratch_at``,
    ``scratch_count``). The shared constant arrays are not in the frame: every
    member reads them from one table (``C``).
    """

    state_count: int
    value_count: int
    shared_count: int
    member_count: int
    scratch_count: int

    @property
    def new_states_at(self) -> int:
        return self.state_count

    @property
    def values_at(self) -> int:
        return 2 * self.state_count

    @property
    def shared_at(self) -> int:
        return self.values_at + self.value_count

    @property
    def member_at(self) -> int:
        return self.shared_at + self.shared_count

    @property
    def scratch_at(self) -> int:
        return self.member_at + self.member_count

    @property
    def size(self) -> int:
        return self.scratch_at + self.scratch_count

    def position(self, at: int) -> int:
        """The frame position of ``at``: itself, or scratch value ``-1 - at`` when negative."""
        return self.scratch_at - 1 - at if at < 0 else at


@dataclass
class Group:
    """The part of a tick program one block recorded in one stage: one block program.

    ``stores`` are (frame position, node): its outputs or new states;
    ``exports`` the nodes later block programs read from the scratch part, with
    their positions; ``key`` the text of its function (its structure) and ``row``
    the index row of this call.
    """

    block: int
    stage: str
    nodes: list[int] = field(default_factory=list)
    stores: list[tuple[int, int]] = field(default_factory=list)
    guards: list[tuple[int, Guard]] = field(default_factory=list)  # (index in the program, guard)
    checked: list[int] = field(default_factory=list)
    exports: dict[int, int] = field(default_factory=dict)
    key: str = ""
    row: list[int] = field(default_factory=list)

    @property
    def size(self) -> int:
        """Lines of its function, about: what compiling it costs."""
        return len(self.nodes) + len(self.row)


@dataclass
class InlineCode:
    """Block programs written out one after the other: their lines, and what they check.

    ``checked`` names the scalar values of the finite check, ``arrays`` its array
    values, ``guards`` the conditions of the guards.
    """

    lines: list[str]
    checked: list[str]
    guards: list[str]
    arrays: list[ArrayRef] = field(default_factory=list)


@dataclass
class CutTrace:
    """A trace cut into block programs, with the frame and tables the driver needs.

    ``ticks[p]`` is tick program p cut; ``records[p]`` its recorders as (position
    among ``recorders``, frame positions of their components); ``constants`` the
    trace's constants (the frame's shared and member parts, and ``C``);
    ``recorders`` the block indices of the recorders.
    """

    ticks: list[TickCut]
    records: list[list[tuple[int, list[int]]]]
    frame: Frame
    constants: ConstantTable
    recorders: list[int]

    def shared(self) -> np.ndarray:
        """The frame's shared constants (scalars)."""
        return np.asarray(self.constants.shared, dtype=np.float64)

    def member(self, members: int) -> np.ndarray:
        """The frame's per-member constants (members × scalars then array elements)."""
        return self.constants.packed_member(members)

    def arrays(self) -> np.ndarray:
        """``C``: the shared constant arrays' elements, one after the other."""
        return self.constants.packed_shared()[len(self.constants.shared) :]


def cut_trace(trace: DiagramTrace, dialect: Dialect) -> CutTrace:
    """Cut every tick program of ``trace`` into block programs (see the module doc).

    ``dialect`` writes the nodes (the numba generator's, with division guards).
    """
    constants = ConstantTable.of(trace)
    n_x, n_v = trace.state_count, trace.value_count
    n_c, n_p = len(constants.shared), constants.packed_member(1).shape[1]
    placing = Frame(n_x, n_v, n_c, n_p, 0)
    blocks = list(trace.plan.diagram.blocks.values())
    widths = [sum(p.width for p in b.output_ports) for b in blocks]
    value_block = [b for b, w in enumerate(widths) for _ in range(w)]
    cuts = [
        TickCut(trace, p, tick, placing, constants, value_block, dialect)
        for p, tick in enumerate(trace.programs)
    ]
    frame = Frame(n_x, n_v, n_c, n_p, max((c.scratch_count for c in cuts), default=0))
    for cut in cuts:
        cut.frame = frame
        for group in cut.groups:
            group.key, group.row = cut.function(group)
    recorders = sorted({r for tick in trace.programs for r, _ in tick.records})
    layout = Layout.of(trace.plan)
    names = list(trace.plan.diagram.blocks)
    records = []
    for cut, tick in zip(cuts, trace.programs, strict=True):
        logged = []
        for r, nodes in tick.records:
            comps = [j for port in layout.input_components(names[r]) for j in port]
            at = [frame.values_at + j for j in comps]
            # An extended program's recorder logs more than its inputs (a tangent program's
            # derivatives): where those nodes are once the outputs are written.
            at += [cut.logged_place(n) for n in nodes[len(comps) :]]
            logged.append((recorders.index(r), at))
        records.append(logged)
    return CutTrace(cuts, records, frame, constants, recorders)


def _constant_place(table: ConstantTable, frame: Frame, p: int, i: int, shaped: bool) -> Place:
    """Where const node i of program p lives: the frame's shared or member part, or ``C``."""
    if shaped:
        name, j = table.array_names[(p, i)]
        if name.startswith("pa"):
            return "F", frame.member_at + table.array_offset(name, j)
        return "C", table.array_offset(name, j) - len(table.shared)
    name = table.names[(p, i)]
    k = int(name[1:])
    return "F", (frame.member_at if name.startswith("p") else frame.shared_at) + k


class TickCut:
    """One tick program cut into block programs, with where each value they read lives.

    ``groups`` are the block programs in the order they run (every ``output``
    one before any ``update`` one); ``snapshots`` the (from, to) frame positions
    copied when the tick starts; ``commits`` the (first flat index, count) runs of
    the states the tick updates (a state kept as one array is one run).
    """

    def __init__(
        self,
        trace: DiagramTrace,
        p: int,
        tick: TickProgram,
        frame: Frame,
        constants: ConstantTable,
        value_block: list[int],
        dialect: Dialect,
    ) -> None:
        self.p, self.tick, self.frame, self.dialect = p, tick, frame, dialect
        self.constants = constants
        self.nodes = tick.program.nodes
        self.commits = _runs(
            [i + e for i, n in tick.state_writes for e in range(self.nodes[n].size)]
        )
        program = tick.program
        live = live_nodes(tick, divide_guards=True)
        position = {trace.plan.slots[name].index: k for k, name in enumerate(tick.active)}
        groups: dict[tuple[int, str], Group] = {}

        def group(block: int, stage: str) -> Group:
            return groups.setdefault((block, stage), Group(block, stage))

        self.owner: dict[int, Group] = {}
        for i, node in enumerate(self.nodes):
            if live[i] and node.op not in _LEAVES:
                g = group(program.block_of[i], program.stage_of[i])
                g.nodes.append(i)
                self.owner[i] = g
        for j, n in tick.writes:
            # A value past the blocks' outputs (a tangent's) is written where it is computed.
            beyond = j >= len(value_block)
            g = (self.owner.get(n) if beyond else None) or group(
                -1 if beyond else value_block[j], "output"
            )
            g.stores.append((frame.values_at + j, n))
            g.checked.append(n)
        # The flat index of each new state, in the order of ``new_states`` (an array state
        # is one node, at its first index; block -1 holds the states of no block).
        state_at = iter(s for s, _ in tick.state_writes)
        for b, new in tick.new_states:
            g = group(b, "update")
            for n in new:
                g.stores.append((frame.new_states_at + next(state_at), n))
                g.checked.append(n)
        for index, guard in enumerate(program.guards):
            group(guard.block, guard.stage).guards.append((index, guard))
        self.groups = sorted(
            # The nodes of no block (-1: a tangent's) last in their stage.
            groups.values(),
            key=lambda g: (g.stage == "update", position.get(g.block, len(position))),
        )
        self.rank = {id(g): r for r, g in enumerate(self.groups)}
        self.written_at: dict[int, int] = {}  # held value j -> rank of the group writing it
        self.output_at: dict[int, int] = {}  # node -> the output position its owner writes it to
        for g in self.groups:
            for at, n in g.stores:
                if g.stage == "output":
                    self.written_at[at - frame.values_at] = self.rank[id(g)]
                    if self.owner.get(n) is g:
                        self.output_at.setdefault(n, at)
        self._written_to: dict[int, int] | None = None  # node -> a held value written with it
        self.scratch_count = 0
        self.snapshot_of: dict[int, int] = {}
        self.snapshot_list: list[tuple[int, int]] = []
        self.home: dict[tuple[int, int], Place] = {}  # (group rank, node) -> where it is read
        for g in self.groups:
            for n in self._reads(g):
                self.home[(self.rank[id(g)], n)] = self._place(g, n)

    def logged_place(self, n: int) -> int:
        """The frame position holding scalar node ``n`` once the tick's outputs are written:
        a held value it is written to or was held in, or its constant's place."""
        node, frame = self.nodes[n], self.frame
        if self._written_to is None:
            self._written_to = {}
            for j, m in self.tick.writes:
                self._written_to.setdefault(m, j)
        if n in self._written_to:
            return frame.values_at + self._written_to[n]
        if node.op == "held" and node.attr not in self.written_at:
            return frame.values_at + node.attr
        if node.op == "const" and not node.shape:
            return _constant_place(self.constants, frame, self.p, n, False)[1]
        raise ValueError(f"node {n} is recorded but held in no place of the frame")

    @property
    def snapshots(self) -> list[tuple[int, int]]:
        return [(self.frame.position(a), self.frame.position(b)) for a, b in self.snapshot_list]

    def _reads(self, g: Group) -> list[int]:
        """The nodes ``g`` reads that it does not compute (``t`` aside), in order of use."""
        seen: dict[int, None] = {}
        mine = set(g.nodes)
        wanted = [a for i in g.nodes for a in self.nodes[i].args]
        wanted += [n for _, n in g.stores] + [guard.node for _, guard in g.guards]
        for n in wanted:
            if n not in mine and self.nodes[n].op != "time":
                seen.setdefault(n, None)
        return list(seen)

    def _place(self, g: Group, n: int) -> Place:
        """Where group ``g`` reads node ``n`` from (a scratch position of the frame negative)."""
        node, frame = self.nodes[n], self.frame
        if node.op == "const":
            return _constant_place(self.constants, frame, self.p, n, bool(node.shape))
        if node.op == "state":  # a scalar, or the first element of an array state
            return "F", node.attr
        if node.op == "held":
            j = node.attr
            if self.written_at.get(j, len(self.groups)) < self.rank[id(g)]:
                if j not in self.snapshot_of:  # overwritten by this tick before g reads it
                    self.snapshot_of[j] = self._new_scratch()
                    self.snapshot_list.append((frame.values_at + j, self.snapshot_of[j]))
                return "F", self.snapshot_of[j]
            return "F", frame.values_at + j
        if node.op == "arg":
            raise ValueError("a tick program has no arguments")
        if n in self.output_at:
            return "F", self.output_at[n]
        owner = self.owner[n]
        if self.rank[id(owner)] >= self.rank[id(g)]:
            raise ValueError(f"node {n} is read before the block that computes it ran")
        if n not in owner.exports:
            owner.exports[n] = self._new_scratch(node.size)
        return "F", owner.exports[n]

    def _new_scratch(self, size: int = 1) -> int:
        """The first of ``size`` new consecutive scratch positions (negative: see Frame)."""
        self.scratch_count += size
        return -(self.scratch_count - size + 1)

    def function(self, g: Group) -> tuple[str, list[int]]:
        """The text of ``g``'s function (its structure alone) and the index row of this call."""
        row: list[int] = []
        return function_source("block", self._code([g], _Slots(self.frame, row))), row

    def inline(self, groups: list[Group]) -> InlineCode:
        """``groups`` (consecutive, in order) written out with their positions."""
        return self._code(groups, _Slots(self.frame, None))

    def _code(self, groups: list[Group], slots: _Slots) -> InlineCode:
        """The lines of ``groups``: every read (through ``slots``), node and store.

        A scalar node that one expression alone reads is written into it (up to
        :data:`_FUSED` operations a line): fewer lines for numba to compile, the
        same operations in the same order. Array nodes are loops
        (:mod:`.array_lines`).
        """
        reads: list[str] = []
        body: list[str] = []
        code = InlineCode([], [], [])
        names: dict[int, str] = {}
        refs: dict[int, ArrayRef] = {}
        uses = _uses(self.nodes, groups)
        weight: dict[int, int] = {}
        arrays = array_writer(self.dialect, _FrameLines)
        counter = [0]

        def fresh(kind: str) -> str:
            counter[0] += 1
            return f"{kind}{counter[0] - 1}"

        def value(n: int, rank: int) -> str | ArrayRef:
            """The text of scalar node ``n``, or the reference of an array one."""
            if n in refs:
                return refs[n]
            if n in names:
                return names[n]
            node = self.nodes[n]
            if node.op == "time":
                return "t"
            local = fresh("e")
            place = self.home[(rank, n)]
            if node.shape:
                lines, ref = slots.array(place, node.size, local)
                reads.extend(lines)
                if node.dtype == "b":  # kept as 0.0 and 1.0: read back as bools
                    reads.append(f"{local}b = np.empty({node.size}, np.bool_)")
                    reads.extend(_loop(node.size, f"{local}b[_e] = {ref.element('_e')} != 0.0"))
                    ref = ArrayRef(f"{local}b", 0, 1, node.size, "b", node.size)
                refs[n] = ref
                return ref
            load = slots.scalar(place)
            reads.append(f"{local} = " + _READ[node.dtype].format(load))
            names[n] = local
            return local

        def store(place: Place, v: str | ArrayRef, dtype: str) -> list[str]:
            if isinstance(v, ArrayRef):
                lines, target = slots.array(place, v.size, fresh("e"))
                element = v.element("_e")
                if v.dtype == "b":
                    element = f"1.0 if {element} else 0.0"
                return lines + _loop(v.size, f"{target.element('_e')} = {element}")
            return [f"{slots.scalar(place)} = {f'1.0 if {v} else 0.0' if dtype == 'b' else v}"]

        for g in groups:
            rank = self.rank[id(g)]
            lines: list[str] = []
            targets: dict[int, Place] = {}  # where each value g stores goes first
            for at, n in [*g.stores, *((at, n) for n, at in g.exports.items())]:
                targets.setdefault(n, ("F", at))
            direct: dict[int, Place] = {}  # float arrays computed in place there: no copy
            for i in g.nodes:
                node = self.nodes[i]
                args = [value(a, rank) for a in node.args]
                local = fresh("n")
                weight[i] = 0
                if node.shape or any(isinstance(a, ArrayRef) for a in args):
                    shapes = [self.nodes[a].shape for a in node.args]
                    in_place = node.shape and node.dtype == "f" and i in targets
                    if in_place:
                        arrays.places[local] = slots.array(targets[i], node.size, fresh("e"))
                    written, result = arrays.node(node, local, args, shapes)
                    if in_place and arrays.places.pop(local, None) is None:
                        direct[i] = targets[i]  # its buffer was that place (not a view)
                    lines += written
                    if isinstance(result, ArrayRef):
                        refs[i] = result
                    else:
                        names[i] = result
                    continue
                written = node_lines(local, node, args, self.dialect)
                weight[i] = 1 + sum(weight.get(a, 0) for a in node.args)
                head = f"{local} = "
                if (
                    uses[i] == 1
                    and node.op not in _NOT_FUSED
                    and weight[i] <= _FUSED
                    and len(written) == 1
                    and written[0].startswith(head)
                ):
                    names[i] = f"({written[0][len(head) :]})"
                    continue
                lines += written
                names[i] = local
                weight[i] = 0
            for at, n in [*g.stores, *((at, n) for n, at in g.exports.items())]:
                if direct.get(n) != ("F", at):
                    lines += store(("F", at), value(n, rank), self.nodes[n].dtype)
            for n in g.checked:
                v = value(n, rank)
                (code.arrays if isinstance(v, ArrayRef) else code.checked).append(v)
            code.guards.extend(value(guard.node, rank) for _, guard in g.guards)
            body += reads + lines
            reads.clear()
        code.lines = body
        return code


class _FrameLines(NumbaLines):
    """numba's array loops, a computed array's buffer the place in the frame it is stored at
    when :attr:`places` names it (its node's lines then write it there: no copy)."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        #: buffer name -> (the lines that reach the place, its reference)
        self.places: dict[str, tuple[list[str], ArrayRef]] = {}

    def buffer(self, name: str, size: int, dtype: str) -> tuple[list[str], ArrayRef]:
        if name in self.places:
            return self.places.pop(name)
        return super().buffer(name, size, dtype)


class _Slots:
    """How code reaches what it reads and writes: positions written in (``row`` None), or
    read from this call's index row (each position appended to ``row``)."""

    def __init__(self, frame: Frame, row: list[int] | None) -> None:
        self.frame, self.row = frame, row

    def _index(self, place: Place) -> str:
        base, at = place
        position = self.frame.position(at) if base == "F" else at
        if self.row is None:
            return str(position)
        self.row.append(position)
        k = len(self.row) - 1
        return f"I[o + {k}]" if k else "I[o]"

    def scalar(self, place: Place) -> str:
        """The text of a scalar's element of the frame."""
        return f"{place[0]}[{self._index(place)}]"

    def array(self, place: Place, size: int, local: str) -> tuple[list[str], ArrayRef]:
        """The reference of ``size`` elements from ``place`` on, and the lines it needs: a
        function of its own points ``local`` at the first (``shift``)."""
        base = place[0]
        if self.row is None:
            return [], ArrayRef(base, int(self._index(place)), 1, size, "f", -1)
        return [f"{local} = shift({base}, {self._index(place)})"], ArrayRef(
            local, 0, 1, size, "f", -1
        )


#: How a scalar of each dtype is read from the frame (where bools are 0.0 or 1.0).
_READ = {"f": "{0}", "b": "{0} != 0.0", "i": "int({0})"}

#: Nodes never written into the expression that reads them: conditional expressions.
_NOT_FUSED = ("select", "b2f")

#: The most operations written into one line.
_FUSED = 8


def _runs(indices: list[int]) -> list[tuple[int, int]]:
    """``indices`` as (first, count) runs of consecutive ones, in order."""
    runs: list[tuple[int, int]] = []
    for i in indices:
        if runs and runs[-1][0] + runs[-1][1] == i:
            runs[-1] = (runs[-1][0], runs[-1][1] + 1)
        else:
            runs.append((i, 1))
    return runs


def _loop(size: int, line: str) -> list[str]:
    return [f"for _e in range({size}):", f"    {line}"]


def _uses(nodes: list, groups: list[Group]) -> dict[int, int]:
    """How many times the lines of ``groups`` read each node (an array node's reads of a
    scalar count twice: it is read in a loop, so never written into it)."""
    uses: dict[int, int] = {}
    read: list[int] = []
    for g in groups:
        for i in g.nodes:
            node = nodes[i]
            looped = bool(node.shape) or any(nodes[a].shape for a in node.args)
            read += [a for a in node.args for _ in range(1 + looped)]
    for g in groups:
        read += [n for _, n in g.stores] + list(g.exports) + g.checked
        read += [guard.node for _, guard in g.guards]
    for n in read:
        uses[n] = uses.get(n, 0) + 1
    return uses


def function_source(name: str, code: InlineCode) -> str:
    """``def name(t, F, C, I, o)`` running ``code``: it returns (the sum of the values it
    checks, whether a guard held); an array it checks makes the sum NaN when one of its
    elements is not finite."""
    body = list(code.lines)
    body += _joined("acc", " + ", code.checked)
    if code.arrays:
        if not code.checked:
            body.append("acc = 0.0")
        for ref in code.arrays:
            body += numba_finite_lines(ref)
    body += _joined("fault", " | ", code.guards)
    total = "acc" if code.checked or code.arrays else "0.0"
    body.append(f"return {total}, {'fault' if code.guards else 'False'}")
    return "\n".join([f"def {name}({ARGUMENTS}):", *("    " + line for line in body)]) + "\n"


def _joined(target: str, operator: str, names: list[str]) -> list[str]:
    """``target`` = ``names`` joined by ``operator``, a line per :data:`_CHUNK` of them."""
    if not names:
        return []
    lines = [f"{target} = {operator.join(names[:_CHUNK])}"]
    for lo in range(_CHUNK, len(names), _CHUNK):
        lines.append(f"{target} = {target}{operator}{operator.join(names[lo : lo + _CHUNK])}")
    return lines
