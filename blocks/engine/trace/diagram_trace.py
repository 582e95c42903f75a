"""Tracing a whole execution plan: one program per distinct set of blocks that hit.

Each tick plan of the hyperperiod (and of the start-up ticks) is traced by
running, in schedule order, every hitting block's ``output`` on traced values,
then the recorders, then every ``update`` — the semantics of the interpreted
loop, recorded instead of computed. Signals flow through the trace: a block's
inputs are the traced (or constant) values its drivers produced earlier in the
same tick, or the held values of drivers that did not hit.

A block that cannot be traced — it declares ``traceable = False`` (user code,
FMUs) or cannot be rewound, or it fails on traced values — becomes an opaque
call: the generated Python calls its ``output``/``update`` as they are, and the
compiled engine is not available for the diagram (:attr:`DiagramTrace.opaque`
says which block kept it from compiling, and why).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import accumulate, count
from typing import Any

from blocks.engine import arrays
from blocks.engine.arrays import Array, array
from blocks.engine.block import Block
from blocks.engine.diagram import Diagram
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import ExecutionPlan
from blocks.engine.trace.ir import Program
from blocks.engine.trace.tracer import Recording, Traced, TracingError


@dataclass
class TickProgram:
    """The program of the blocks ``active`` at a tick, and where its values go.

    ``writes`` pairs each output component (its flat index in the value vector)
    with the node that computes it; ``records`` gives each recorder hit as
    (recorder index, nodes of its components); ``new_states`` each updated
    block as (block index, nodes of its new state) and ``state_writes`` the same as
    (flat state index, node); ``checked`` the nodes whose
    finiteness is checked at the end of the tick (the interpreted loop checks
    every value and state).
    """

    active: tuple[str, ...]
    program: Program
    writes: list[tuple[int, int]] = field(default_factory=list)
    records: list[tuple[int, list[int]]] = field(default_factory=list)
    new_states: list[tuple[int, list[int]]] = field(default_factory=list)
    state_writes: list[tuple[int, int]] = field(default_factory=list)
    checked: list[int] = field(default_factory=list)


@dataclass
class DiagramTrace:
    """Every tick program of a plan, with the layout of the flat value and state vectors.

    ``value_offset[slot]`` is the first flat index of an output slot's components
    (from ``value_widths``); ``state_offset[b]`` that of block b's state; ``phase_programs[p]`` and
    ``startup_programs[k]`` index :attr:`programs`. ``opaque`` maps each block
    that runs as an opaque call to the reason it could not be traced.
    """

    plan: ExecutionPlan
    programs: list[TickProgram]
    phase_programs: list[int]
    startup_programs: list[int]
    value_widths: list[int]  # of each output port, in slot order
    state_widths: list[int]  # of each block's state, in block order
    opaque: dict[str, str]
    #: (first flat index, size) of each block state the programs read and write as one
    #: array (a long ``array_state``), in flat order; every other state component is a scalar.
    state_arrays: list[tuple[int, int]] = field(default_factory=list)
    #: The traced continuous part (None: the diagram has none, or it did not trace).
    continuous: Any = None
    #: Why the continuous part did not trace (None: it did, or there is none).
    continuous_untraced: str | None = None

    @property
    def value_offset(self) -> list[int]:
        """The flat index of each output slot's first component."""
        return offsets(self.value_widths)

    @property
    def state_offset(self) -> list[int]:
        """The flat index of each block's first state component."""
        return offsets(self.state_widths)

    @property
    def value_count(self) -> int:
        """Components of all output slots."""
        return sum(self.value_widths)

    @property
    def state_count(self) -> int:
        """Components of all states."""
        return sum(self.state_widths)


def offsets(widths: list[int]) -> list[int]:
    """Where each of consecutive parts of these widths starts in the flat vector."""
    return [0, *accumulate(widths)][:-1]


def traceable(block: Block) -> str | None:
    """None if ``block`` may be traced, else why not (it runs user code or outside state)."""
    if not block.rewindable:
        return f"{type(block).__name__} keeps state outside the run (it cannot be rewound)"
    if not block.traceable:
        return f"{type(block).__name__} runs Python code that is not traced"
    return None


def whole_state(block: Block, size: int) -> bool:
    """Whether the traced programs keep ``block``'s state of ``size`` as one array node."""
    return block.array_state and size > arrays.SMALL and not block.is_continuous


def trace_plan(plan: ExecutionPlan, merge_constants: bool = True) -> DiagramTrace:
    """Trace every distinct tick plan of ``plan``.

    ``merge_constants=False`` keeps every constant a block records as its own node
    (see :class:`~blocks.engine.trace.tracer.Recording`); the values computed are the same.
    """
    diagram = plan.diagram
    names = list(diagram.blocks)
    blocks = [diagram.blocks[n] for n in names]
    value_widths = [p.width for b in blocks for p in b.output_ports]
    state_widths = [len(b.initial_state()) for b in blocks]
    opaque = {n: why for n, b in zip(names, blocks, strict=True) if (why := traceable(b))}
    layout = Layout(plan, offsets(value_widths), offsets(state_widths))

    # A block found opaque in a later tick makes earlier traces stale: trace until stable.
    while True:
        known = len(opaque)
        programs, phases, startup = _trace_ticks(plan, layout, opaque, merge_constants)
        if len(opaque) == known:
            break
    whole = [
        (layout.state_offset[i], n)
        for i, (name, block) in enumerate(zip(names, blocks, strict=True))
        if name not in opaque and whole_state(block, n := state_widths[i])
    ]
    continuous, untraced = _trace_continuous_part(plan)
    return DiagramTrace(
        plan=plan,
        programs=programs,
        phase_programs=phases,
        startup_programs=startup,
        value_widths=value_widths,
        state_widths=state_widths,
        opaque=opaque,
        state_arrays=whole,
        continuous=continuous,
        continuous_untraced=untraced,
    )


def trace_diagram(
    diagram: Diagram, base_step: float | None = None, merge_constants: bool = True
) -> DiagramTrace:
    """The traced programs of a single run of ``diagram`` at ``base_step`` (s).

    For code generators outside the engine (an FMU exporter): the plan is
    compiled here, so callers need not know the engine's backends.
    """
    from blocks.engine.backend import SCALAR
    from blocks.engine.schedule import compile_plan

    return trace_plan(compile_plan(diagram, SCALAR, base_step), merge_constants)


def _trace_continuous_part(plan: ExecutionPlan) -> tuple[Any, str | None]:
    """The traced continuous part of ``plan`` (None if none), or why it does not trace."""
    from blocks.engine.continuous.part import continuous_part
    from blocks.engine.trace.continuous_trace import trace_continuous

    part = continuous_part(plan)
    if part is None:
        return None, None
    try:
        return trace_continuous(plan, part), None
    except TracingError as exc:
        return None, str(exc)


def _trace_ticks(
    plan: ExecutionPlan, layout: Layout, opaque: dict[str, str], merge_constants: bool = True
) -> tuple[list[TickProgram], list[int], list[int]]:
    """One program per distinct active set; which program each phase and start-up tick runs."""
    programs: list[TickProgram] = []
    by_active: dict[tuple[str, ...], int] = {}

    def program_for(active: tuple[str, ...]) -> int:
        if active not in by_active:
            by_active[active] = len(programs)
            programs.append(_trace_tick(active, layout, opaque, merge_constants))
        return by_active[active]

    phases = [program_for(_active(tick, plan)) for tick in plan.phases]
    startup = [program_for(_active(tick, plan)) for tick in plan.startup]
    return programs, phases, startup


def _active(tick: Any, plan: ExecutionPlan) -> tuple[str, ...]:
    """The blocks a tick plan runs, in schedule order (recorders included)."""
    hit = {row[0] for row in tick.outputs} | {row[0] for row in tick.updates}
    hit |= {row[0] for row in tick.records}
    return tuple(n for n in plan.order if plan.slots[n].index in hit)


class Layout:
    """Where each block's values and state live in the flat vectors (ticks and continuous part)."""

    @classmethod
    def of(cls, plan: ExecutionPlan) -> Layout:
        """The layout of ``plan``: its output ports and block states end to end."""
        blocks = list(plan.diagram.blocks.values())
        values = [p.width for b in blocks for p in b.output_ports]
        return cls(plan, offsets(values), offsets([len(b.initial_state()) for b in blocks]))

    def __init__(self, plan: ExecutionPlan, value_offset: list[int], state_offset: list[int]):
        self.plan = plan
        self.value_offset = value_offset
        self.state_offset = state_offset

    def input_components(self, name: str) -> list[list[int]]:
        """For each input port of block ``name``, the flat indices of its driver's components."""
        slot = self.plan.slots[name]
        return self._components(slot.inputs, self.plan.diagram.blocks[name].input_ports)

    def output_components(self, name: str) -> list[list[int]]:
        """For each output port of block ``name``, the flat indices of its components."""
        slot = self.plan.slots[name]
        return self._components(slot.outputs, self.plan.diagram.blocks[name].output_ports)

    def _components(self, slots: Any, ports: Any) -> list[list[int]]:
        offset = self.value_offset
        return [
            list(range(offset[s], offset[s] + p.width)) for s, p in zip(slots, ports, strict=True)
        ]


_serial = count()


def _trace_tick(
    active: tuple[str, ...], layout: Layout, opaque: dict[str, str], merge_constants: bool = True
) -> TickProgram:
    plan = layout.plan
    diagram = plan.diagram
    rec = Recording(merge_constants)
    t = rec.leaf("time", None)
    current: dict[int, Any] = {}

    def value(j: int) -> Any:
        if j not in current:
            current[j] = rec.leaf("held", j)
        return current[j]

    tick = TickProgram(active=active, program=rec.program)
    states: dict[str, tuple] = {}
    stateful: list[str] = []
    for name in active:
        block = diagram.blocks[name]
        index = plan.slots[name].index
        off = layout.state_offset[index]
        n = len(block.initial_state())
        if whole_state(block, n) and name not in opaque:
            states[name] = Array((n,), node=rec.leaf("state", off, shape=(n,)))
        else:
            states[name] = tuple(rec.leaf("state", off + i) for i in range(n))
        if isinstance(block, Recorder):
            continue
        if n:
            stateful.append(name)
        if not block.output_ports or getattr(block, "external", False):
            continue  # an external input (Inport) is read as a held value, never computed
        rec.block, rec.stage = index, "output"
        ins = port_values(layout.input_components(name), value)
        out = _call(
            rec,
            block,
            name,
            "output",
            t,
            states[name],
            ins,
            opaque,
            [p.width for p in block.output_ports],
        )
        for comps, values in zip(layout.output_components(name), out, strict=True):
            for j, v in zip(comps, values, strict=True):
                current[j] = v
                tick.writes.append((j, node_of(rec, v)))
    for name in active:
        block = diagram.blocks[name]
        if isinstance(block, Recorder):
            comps = [j for port in layout.input_components(name) for j in port]
            tick.records.append((plan.slots[name].index, [node_of(rec, value(j)) for j in comps]))
    for name in stateful:
        block = diagram.blocks[name]
        index = plan.slots[name].index
        rec.block, rec.stage = index, "update"
        ins = port_values(layout.input_components(name), value)
        new = _call(rec, block, name, "update", t, states[name], ins, opaque, [len(states[name])])
        if isinstance(states[name], Array) and name not in opaque:  # the state is one array
            new_nodes = [whole_array(rec, new[0], len(states[name]))]
        else:
            new_nodes = [node_of(rec, v) for v in new[0]]
        tick.new_states.append((index, new_nodes))
        off = layout.state_offset[index]
        tick.state_writes += [(off + i, n) for i, n in enumerate(new_nodes)]
    tick.checked = [n for _, n in tick.writes] + [n for _, ns in tick.new_states for n in ns]
    return tick


def whole_array(rec: Recording, value: Any, size: int) -> int:
    """The float vector node of an array state's new value (an Array or its components)."""
    from blocks.engine.arrays import _node_of

    vector = array(value).reshape(size)
    node = _node_of(vector, rec)
    if node.dtype != "f":
        node = Traced(rec, _as_float(rec, node))
    return node.index


def node_of(rec: Recording, v: Any) -> int:
    """The float node of a traced value or of a constant (a bool as 0.0/1.0)."""
    if isinstance(v, Traced):
        return v.index if v.dtype == "f" else _as_float(rec, v)
    return rec.constant(v)


def _as_float(rec: Recording, v: Traced) -> int:
    return rec.add("b2f", (v.index,), None, "f", v.shape)


def _length(value: Any) -> int:
    return value.size if isinstance(value, Array) else len(value)


def port_values(ports: list[list[int]], value: Any) -> tuple:
    return tuple(tuple(value(j) for j in port) for port in ports)


def _call(
    rec: Recording,
    block: Block,
    name: str,
    stage: str,
    t: Traced,
    state: tuple,
    inputs: tuple,
    opaque: dict[str, str],
    widths: list[int],
) -> list[tuple]:
    """The traced result of ``block.<stage>``: per port (or, for update, one) tuple of values."""
    if name not in opaque:
        n_guards = len(rec.program.guards)
        try:
            result = getattr(block, stage)(t, state, inputs)
            if stage == "update" and isinstance(state, Array):  # kept whole: no element nodes
                shaped = [result if isinstance(result, Array) else tuple(result)]
            else:
                shaped = [tuple(result)] if stage == "update" else [tuple(p) for p in result]
            if [_length(p) for p in shaped] != widths:
                raise TracingError(
                    f"{stage}() returned widths {[_length(p) for p in shaped]}, not {widths}"
                )
            return shaped
        except Exception as exc:  # any failure on traced values: the block runs opaque
            del rec.program.guards[n_guards:]  # its nodes stay; nothing reads them
            opaque[name] = f"{type(exc).__name__}: {exc}"
    flat = [v for port in inputs for v in port]
    args = tuple(
        (v.index if v.dtype == "f" else _as_float(rec, v))
        if isinstance(v, Traced)
        else rec.constant(v)
        for v in (*state, *flat)
    )
    call = rec.add("opaque", args, (rec.block, stage, next(_serial)), "f")
    parts = iter(range(sum(widths)))
    return [
        tuple(Traced(rec, rec.add("part", (call,), next(parts), "f")) for _ in range(w))
        for w in widths
    ]
