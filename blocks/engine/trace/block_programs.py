"""The tick programs of a trace cut into block programs: the part each block recorded.

A tick program is one list of nodes for all the blocks that hit at a tick; each
node was recorded by one block in one stage (``output`` or ``update``). Cut
along those lines, a tick is a sequence of *block programs*, one per block and
stage, in the order they were traced. The compiled engine writes a block
program either as a function of its structure alone,

    def block(t, F, I, o):          # -> (the sum of its checked values, whether a guard held)

where ``F`` is the member's *frame* (:class:`Frame`, one float64 array holding
every value of the run: states, new states, held outputs, constants, scratch)
and ``I[o], I[o + 1], ...`` the frame positions of what this instance reads and
writes — so that a thousand gains of other values and other wiring are one
function called with a thousand index rows — or inline, with its positions
written out, among the other block programs of a chunk of straight-line code
(:meth:`TickCut.inline`).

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

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from blocks.engine.trace.diagram_trace import DiagramTrace, Layout, TickProgram
from blocks.engine.trace.ir import Guard, is_member_constant
from blocks.engine.trace.lines import Dialect, live_nodes, node_lines

#: The leaves of a program: values a block program reads rather than computes.
_LEAVES = ("const", "time", "state", "held", "arg")

#: The values summed per line of a finite check.
_CHUNK = 50

#: The parameters of a block program's function: the time, the frame, the index table
#: and the offset of this call's index row.
ARGUMENTS = "t, F, I, o"


@dataclass(frozen=True)
class Frame:
    """Where the values of one member's run live in its frame (a float64 array).

    In order: the flat states (``state_count`` of them, from 0), the new states
    of the tick (``new_states_at``), the held outputs (``values_at``), the shared
    constants (``shared_at``), the member's own constants (``member_at``) and the
    scratch values of the tick (``scratch_at``, ``scratch_count``).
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

    ``checked`` names the values of the finite check, ``guards`` the conditions of
    the guards.
    """

    lines: list[str]
    checked: list[str]
    guards: list[str]


@dataclass
class CutTrace:
    """A trace cut into block programs, with the frame and tables the driver needs.

    ``ticks[p]`` is tick program p cut; ``records[p]`` its recorders as (position
    among ``recorders``, frame positions of their components); ``shared`` and
    ``member`` the constants (``member[i]`` one array of values per member);
    ``recorders`` the block indices of the recorders.
    """

    ticks: list[TickCut]
    records: list[list[tuple[int, list[int]]]]
    frame: Frame
    shared: list[float]
    member: list[Any]
    recorders: list[int]


def cut_trace(trace: DiagramTrace, dialect: Dialect) -> CutTrace:
    """Cut every tick program of ``trace`` into block programs (see the module doc).

    ``dialect`` writes the nodes (the numba generator's, with division guards).
    """
    shared, member, constant_at = _constants(trace)
    n_x, n_v = trace.state_count, trace.value_count
    placing = Frame(n_x, n_v, len(shared), len(member), 0)
    blocks = list(trace.plan.diagram.blocks.values())
    widths = [sum(p.width for p in b.output_ports) for b in blocks]
    value_block = [b for b, w in enumerate(widths) for _ in range(w)]
    cuts = [
        TickCut(trace, p, tick, placing, constant_at, value_block, dialect)
        for p, tick in enumerate(trace.programs)
    ]
    frame = Frame(
        n_x, n_v, len(shared), len(member), max((c.scratch_count for c in cuts), default=0)
    )
    for cut in cuts:
        cut.frame = frame
        for group in cut.groups:
            group.key, group.row = cut.function(group)
    recorders = sorted({r for tick in trace.programs for r, _ in tick.records})
    layout = Layout.of(trace.plan)
    names = list(trace.plan.diagram.blocks)
    records = []
    for tick in trace.programs:
        logged = []
        for r, _nodes in tick.records:
            comps = [j for port in layout.input_components(names[r]) for j in port]
            logged.append((recorders.index(r), [frame.values_at + j for j in comps]))
        records.append(logged)
    return CutTrace(cuts, records, frame, shared, member, recorders)


def _constants(trace: DiagramTrace) -> tuple[list[float], list[Any], dict[tuple[int, int], int]]:
    """The trace's constants (shared, per-member), and each const node's offset from the first.

    Numbered as :class:`~.lines.ConstantTable` numbers them, the per-member ones
    after all the shared ones (as they follow them in the frame).
    """
    shared: list[float] = []
    member: list[Any] = []
    shared_of: dict[tuple[int, int], int] = {}
    member_of: dict[tuple[int, int], int] = {}
    for p, tick in enumerate(trace.programs):
        for i, node in enumerate(tick.program.nodes):
            if node.op != "const":
                continue
            if is_member_constant(node.attr):
                member_of[(p, i)] = len(member)
                member.append(node.attr)
            else:
                shared_of[(p, i)] = len(shared)
                shared.append(float(node.attr))
    return shared, member, shared_of | {k: len(shared) + n for k, n in member_of.items()}


class TickCut:
    """One tick program cut into block programs, with where each value they read lives.

    ``groups`` are the block programs in the order they run (every ``output``
    one before any ``update`` one); ``snapshots`` the (from, to) frame positions
    copied when the tick starts; ``commits`` the flat indices of the states the
    tick updates.
    """

    def __init__(
        self,
        trace: DiagramTrace,
        p: int,
        tick: TickProgram,
        frame: Frame,
        constant_at: dict[tuple[int, int], int],
        value_block: list[int],
        dialect: Dialect,
    ) -> None:
        self.p, self.tick, self.frame, self.dialect = p, tick, frame, dialect
        self.constant_at = constant_at
        self.nodes = tick.program.nodes
        self.commits = [i for i, _ in tick.state_writes]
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
            g = group(value_block[j], "output")
            g.stores.append((frame.values_at + j, n))
            g.checked.append(n)
        state_offset = trace.state_offset
        for b, new in tick.new_states:
            g = group(b, "update")
            for k, n in enumerate(new):
                g.stores.append((frame.new_states_at + state_offset[b] + k, n))
                g.checked.append(n)
        for index, guard in enumerate(program.guards):
            group(guard.block, guard.stage).guards.append((index, guard))
        self.groups = sorted(
            groups.values(), key=lambda g: (g.stage == "update", position[g.block])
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
        self.scratch_count = 0
        self.snapshot_of: dict[int, int] = {}
        self.snapshot_list: list[tuple[int, int]] = []
        self.home: dict[tuple[int, int], int] = {}  # (group rank, node) -> frame position
        for g in self.groups:
            for n in self._reads(g):
                self.home[(self.rank[id(g)], n)] = self._place(g, n)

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

    def _place(self, g: Group, n: int) -> int:
        """The frame position group ``g`` reads node ``n`` from (scratch ones negative)."""
        node, frame = self.nodes[n], self.frame
        if node.op == "const":
            return frame.shared_at + self.constant_at[(self.p, n)]
        if node.op == "state":
            return node.attr
        if node.op == "held":
            j = node.attr
            if self.written_at.get(j, len(self.groups)) < self.rank[id(g)]:
                if j not in self.snapshot_of:  # overwritten by this tick before g reads it
                    self.snapshot_of[j] = self._new_scratch()
                    self.snapshot_list.append((frame.values_at + j, self.snapshot_of[j]))
                return self.snapshot_of[j]
            return frame.values_at + j
        if node.op == "arg":
            raise ValueError("a tick program has no arguments")
        if n in self.output_at:
            return self.output_at[n]
        owner = self.owner[n]
        if self.rank[id(owner)] >= self.rank[id(g)]:
            raise ValueError(f"node {n} is read before the block that computes it ran")
        if n not in owner.exports:
            owner.exports[n] = self._new_scratch()
        return owner.exports[n]

    def _new_scratch(self) -> int:
        self.scratch_count += 1
        return -self.scratch_count

    def function(self, g: Group) -> tuple[str, list[int]]:
        """The text of ``g``'s function (its structure alone) and the index row of this call."""
        row: list[int] = []

        def slot(at: int) -> str:
            row.append(self.frame.position(at))
            return f"F[I[o + {len(row) - 1}]]" if len(row) > 1 else "F[I[o]]"

        return function_source("block", self._code([g], slot)), row

    def inline(self, groups: list[Group]) -> InlineCode:
        """``groups`` (consecutive, in order) written out with their frame positions."""
        return self._code(groups, lambda at: f"F[{self.frame.position(at)}]")

    def _code(self, groups: list[Group], slot: Callable[[int], str]) -> InlineCode:
        """The lines of ``groups``: every read (through ``slot``), node and store.

        A node that one expression alone reads is written into it (up to
        :data:`_FUSED` operations a line): fewer lines for numba to compile, the
        same operations in the same order.
        """
        reads: list[str] = []
        body: list[str] = []
        checked: list[str] = []
        guards: list[str] = []
        names: dict[int, str] = {}
        uses = _uses(self.nodes, groups)
        weight: dict[int, int] = {}
        counter = [0]

        def fresh(kind: str) -> str:
            counter[0] += 1
            return f"{kind}{counter[0] - 1}"

        def name(n: int, rank: int) -> str:
            if n in names:
                return names[n]
            node = self.nodes[n]
            if node.op == "time":
                return "t"
            local = fresh("e")
            load = slot(self.home[(rank, n)])
            reads.append(f"{local} = {load}" + ("" if node.dtype == "f" else " != 0.0"))
            names[n] = local
            return local

        for g in groups:
            rank = self.rank[id(g)]
            lines: list[str] = []
            for i in g.nodes:
                node = self.nodes[i]
                args = [name(a, rank) for a in node.args]
                local = fresh("n")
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
                value = name(n, rank)
                if self.nodes[n].dtype == "b":
                    value = f"1.0 if {value} else 0.0"
                lines.append(f"{slot(at)} = {value}")
            checked += [name(n, rank) for n in g.checked]
            guards += [name(guard.node, rank) for _, guard in g.guards]
            body += reads + lines
            reads.clear()
        return InlineCode(body, checked, guards)


#: Nodes never written into the expression that reads them: conditional expressions.
_NOT_FUSED = ("select", "b2f")

#: The most operations written into one line.
_FUSED = 8


def _uses(nodes: list, groups: list[Group]) -> dict[int, int]:
    """How many times the lines of ``groups`` read each node."""
    uses: dict[int, int] = {}
    read = [a for g in groups for i in g.nodes for a in nodes[i].args]
    for g in groups:
        read += [n for _, n in g.stores] + list(g.exports) + g.checked
        read += [guard.node for _, guard in g.guards]
    for n in read:
        uses[n] = uses.get(n, 0) + 1
    return uses


def function_source(name: str, code: InlineCode) -> str:
    """``def name(t, F, I, o)`` running ``code``: it returns (the sum of the values it
    checks, whether a guard held)."""
    body = list(code.lines)
    body += _joined("acc", " + ", code.checked)
    body += _joined("fault", " | ", code.guards)
    body.append(f"return {'acc' if code.checked else '0.0'}, {'fault' if code.guards else 'False'}")
    return "\n".join([f"def {name}({ARGUMENTS}):", *("    " + line for line in body)]) + "\n"


def _joined(target: str, operator: str, names: list[str]) -> list[str]:
    """``target`` = ``names`` joined by ``operator``, a line per :data:`_CHUNK` of them."""
    if not names:
        return []
    lines = [f"{target} = {operator.join(names[:_CHUNK])}"]
    for lo in range(_CHUNK, len(names), _CHUNK):
        lines.append(f"{target} = {target}{operator}{operator.join(names[lo : lo + _CHUNK])}")
    return lines
