"""The scheduler: a diagram compiled once into an execution plan.

Compiling resolves every sample time to whole ticks of the base step, orders
the blocks so that each block's output is computed after the outputs it
depends on directly (feedthrough), refuses algebraic loops with the cycle
spelled out port by port, and lays every output port into one flat slot list
that the run loop indexes. The semantics are written down in
``docs/scheduler.md``:

* time is the integer tick k; t = k * base_step, never a running float sum;
* a block with period p and offset o ticks *hits* at k = o, o + p, o + 2p, ...;
  blocks without a sample time hit at every tick;
* at tick k: the outputs of the blocks that hit, in feedthrough order; then the
  recorders that hit; then the updates of the blocks that hit;
* between hits a block's outputs hold their last values (zero before the first hit).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from blocks.engine.backend import Backend
from blocks.engine.block import FINEST_STEP, Block, base_step_of
from blocks.engine.diagram import Connection, Diagram, Endpoint
from blocks.engine.recorder import Recorder
from blocks.engine.scoped_names import split_last
from blocks.engine.subsystem import flatten
from blocks.errors import AlgebraicLoopError, DiagramError, SampleTimeError

#: Hyperperiods longer than this many ticks are refused (the plan keeps one entry per phase).
MAX_HYPERPERIOD = 1_000_000


@dataclass
class BlockSlot:
    """Where one block lives in a run: its state index, output slots and rate in ticks."""

    name: str
    block: Block
    index: int
    outputs: range  # slots of its output ports, in declaration order
    inputs: tuple[int, ...]  # slot of the driver of each input port, in declaration order
    period: int
    offset: int


@dataclass
class TickPlan:
    """What one phase of the hyperperiod runs, in order.

    ``outputs`` rows are ``(index, output_fn, get_inputs, lo, hi)``; ``records``
    rows are ``(recorder index, get_inputs)``; ``updates`` rows are
    ``(index, update_fn, get_inputs)``. ``index`` is the block's state index.
    """

    outputs: list[tuple] = field(default_factory=list)
    records: list[tuple] = field(default_factory=list)
    updates: list[tuple] = field(default_factory=list)


@dataclass
class ExecutionPlan:
    """A compiled diagram: the order, the slot layout and one tick plan per phase."""

    diagram: Diagram
    base_step: float
    order: list[str]
    slots: dict[str, BlockSlot]
    slot_names: list[str]  # "block.port" of each slot
    phases: list[TickPlan]  # indexed by k % hyperperiod, for k >= startup
    startup: list[TickPlan]  # indexed by k, for k < len(startup)
    backend: Backend
    recorders: list[str]

    @property
    def hyperperiod(self) -> int:
        """Ticks after which the pattern of hits repeats."""
        return len(self.phases)

    def plan_at(self, k: int) -> TickPlan:
        """The tick plan of tick ``k``."""
        return self.startup[k] if k < len(self.startup) else self.phases[k % len(self.phases)]

    def slot_of(self, signal: str | Endpoint) -> int:
        """The slot index of an output port ``block.port``."""
        name = str(signal)
        if name not in self.slot_names:
            raise DiagramError(f"no output port {name!r} in the diagram")
        return self.slot_names.index(name)


def resolve_base_step(diagram: Diagram, base_step: float | None) -> float:
    """The run's base step (s): the one given, or the largest that divides every period."""
    if base_step is not None:
        if not (base_step > 0) or not math.isfinite(base_step):
            raise SampleTimeError(f"the base step must be positive and finite, got {base_step!r}")
        return float(base_step)
    for name, block in diagram.blocks.items():
        st = block.sample_time
        if st is not None and (st.period < FINEST_STEP or 0 < st.offset < FINEST_STEP):
            raise SampleTimeError(
                f"block {name!r}: the sample time {st.period!r} s (offset {st.offset!r} s) is "
                f"finer than the engine resolves ({FINEST_STEP} s)",
                block=name,
            )
    periods = [b.sample_time.period for b in diagram.blocks.values() if b.sample_time]
    offsets = [
        b.sample_time.offset
        for b in diagram.blocks.values()
        if b.sample_time and b.sample_time.offset
    ]
    step = base_step_of(periods + offsets)
    if step is None:
        raise SampleTimeError("no block has a sample time: give the base step")
    return step


def compile_plan(
    diagram: Diagram, backend: Backend, base_step: float | None = None
) -> ExecutionPlan:
    """Compile ``diagram`` for ``backend``; raises DiagramError for any structural fault.

    A diagram with subsystems is compiled flattened (``plan.diagram`` is the flat one).
    """
    diagram = flatten(diagram)
    diagram.check()
    step = resolve_base_step(diagram, base_step)
    order = feedthrough_order(diagram)

    slot_names: list[str] = []
    out_ranges: dict[str, range] = {}
    for name in diagram.blocks:
        lo = len(slot_names)
        slot_names.extend(f"{name}.{p.name}" for p in diagram.blocks[name].output_ports)
        out_ranges[name] = range(lo, len(slot_names))
    slot_index = {s: i for i, s in enumerate(slot_names)}

    slots: dict[str, BlockSlot] = {}
    for index, (name, block) in enumerate(diagram.blocks.items()):
        inputs = tuple(
            slot_index[str(diagram.driver(Endpoint(name, p.name)))] for p in block.input_ports
        )
        period, offset = (1, 0)
        if block.sample_time is not None:
            try:
                period, offset = block.sample_time.in_ticks(step)
            except SampleTimeError as exc:
                raise SampleTimeError(f"block {name!r}: {exc.message}", block=name) from exc
        slots[name] = BlockSlot(name, block, index, out_ranges[name], inputs, period, offset)

    hyper = 1
    for s in slots.values():
        hyper = hyper * s.period // math.gcd(hyper, s.period)
        if hyper > MAX_HYPERPERIOD:
            raise SampleTimeError(
                f"block {s.name!r}: its period of {s.period} base steps makes the hyperperiod "
                f"of the diagram more than {MAX_HYPERPERIOD} base steps; choose periods with a "
                "smaller common multiple",
                block=s.name,
            )
    startup_len = max((s.offset for s in slots.values()), default=0)

    kernels = {name: (diagram.blocks[name].output, diagram.blocks[name].update) for name in order}
    cache: dict[tuple[str, ...], TickPlan] = {}

    def plan_for(active: tuple[str, ...]) -> TickPlan:
        if active not in cache:
            cache[active] = _tick_plan(active, slots, kernels)
        return cache[active]

    def active_at(k: int, started: bool) -> tuple[str, ...]:
        return tuple(
            n
            for n in order
            if (k - slots[n].offset) % slots[n].period == 0 and (started or k >= slots[n].offset)
        )

    startup = [plan_for(active_at(k, False)) for k in range(startup_len)]
    phases = [plan_for(active_at(k, True)) for k in range(hyper)]
    return ExecutionPlan(
        diagram=diagram,
        base_step=step,
        order=order,
        slots=slots,
        slot_names=slot_names,
        phases=phases,
        startup=startup,
        backend=backend,
        recorders=[n for n in order if isinstance(diagram.blocks[n], Recorder)],
    )


def input_getter(slots: Sequence[int]) -> Callable[[list], Sequence]:
    """A C-level function that reads the given slots of the value list, as a sequence."""
    if not slots:
        return operator.itemgetter(slice(0, 0))
    lo = slots[0]
    if list(slots) == list(range(lo, lo + len(slots))):
        return operator.itemgetter(slice(lo, lo + len(slots)))
    return operator.itemgetter(*slots)


def _tick_plan(active: tuple[str, ...], slots: dict[str, BlockSlot], kernels: dict) -> TickPlan:
    plan = TickPlan()
    for name in active:
        s = slots[name]
        get = input_getter(s.inputs)
        out_fn, upd_fn = kernels[name]
        if isinstance(s.block, Recorder):
            plan.records.append((s.index, get))
            continue
        if s.block.output_ports:
            plan.outputs.append((s.index, out_fn, get, s.outputs.start, s.outputs.stop))
        if s.block.has_state:
            plan.updates.append((s.index, upd_fn, get))
    return plan


# -- ordering and algebraic loops ----------------------------------------------------------


def feedthrough_order(diagram: Diagram) -> list[str]:
    """Block names in an order where each block follows the blocks that feed it directly.

    Ties keep the order in which blocks were added. An algebraic loop raises
    :class:`AlgebraicLoopError` with the cycle spelled out port by port.
    """
    names = list(diagram.blocks)
    after: dict[str, set[str]] = {n: set() for n in names}  # n must run after these
    for c in diagram.connections:
        block = diagram.blocks[c.target.block]
        if any(c.target.port in deps for deps in block.feedthrough_map.values()):
            after[c.target.block].add(c.source.block)

    # Kahn's algorithm by levels: a block's level is one more than the highest level of the
    # blocks it waits for; the order is by level, then by insertion (linear in the diagram).
    waiting = {n: len(after[n]) for n in names}
    feeds: dict[str, list[str]] = {n: [] for n in names}
    for n in names:
        for source in after[n]:
            feeds[source].append(n)
    level = dict.fromkeys(names, 0)
    ready = [n for n in names if waiting[n] == 0]
    done = 0
    while ready:
        n = ready.pop()
        done += 1
        for m in feeds[n]:
            level[m] = max(level[m], level[n] + 1)
            waiting[m] -= 1
            if waiting[m] == 0:
                ready.append(m)
    if done < len(names):
        raise _loop_error(diagram, [n for n in names if waiting[n] > 0])
    rank = {n: i for i, n in enumerate(names)}
    return sorted(names, key=lambda n: (level[n], rank[n]))


def _loop_error(diagram: Diagram, stuck: list[str]) -> AlgebraicLoopError:
    cycle = find_port_cycle(diagram, set(stuck))
    if cycle is None:
        # Every output of a block is computed in one call: a cycle through an
        # output that does not feed through is still a cycle between the calls.
        cycle = find_call_cycle(diagram, stuck)
        blocks_in = _blocks_of(cycle)
        return AlgebraicLoopError(
            f"blocks {', '.join(blocks_in)} depend on each other's outputs in one tick: "
            f"{' -> '.join([*cycle, cycle[0]])}; each block computes all its outputs in one "
            "call, so split a block whose outputs differ in feedthrough",
            cycle=cycle,
        )
    spelled = " -> ".join([*cycle, cycle[0]])
    blocks_in = _blocks_of(cycle)
    return AlgebraicLoopError(
        f"algebraic loop through blocks {', '.join(blocks_in)}: {spelled}; "
        "break it with a block without direct feedthrough (a unit delay, or a state)",
        cycle=cycle,
    )


def _blocks_of(cycle: list[str]) -> list[str]:
    blocks_in: list[str] = []
    for end in cycle:
        b = split_last(end)[0]
        if b not in blocks_in:
            blocks_in.append(b)
    return blocks_in


def find_call_cycle(diagram: Diagram, stuck: list[str]) -> list[str]:
    """A cycle of blocks among ``stuck`` each needing the previous one's output, as ports.

    ``stuck`` are blocks that cannot be ordered: each waits for the output of another
    of them on a feedthrough input, so walking back from any of them along such wires
    comes round. The cycle reads ``a.u -> a.y -> b.u -> ...`` like a port cycle, but a
    step ``a.u -> a.y`` may be one where ``a.y`` does not depend on ``a.u`` and is merely
    computed in the same call.
    """
    among = set(stuck)
    wire_into: dict[str, Connection] = {}
    for c in diagram.connections:
        block = diagram.blocks[c.target.block]
        if (
            c.source.block in among
            and c.target.block in among
            and c.target.block not in wire_into
            and any(c.target.port in deps for deps in block.feedthrough_map.values())
        ):
            wire_into[c.target.block] = c
    walk: list[Connection] = []
    seen: dict[str, int] = {}
    name = stuck[0]
    while name not in seen:
        seen[name] = len(walk)
        walk.append(wire_into[name])
        name = wire_into[name].source.block
    wires = walk[seen[name] :][::-1]  # in signal order
    ports = [
        str(end)
        for i, w in enumerate(wires)
        for end in (w.target, wires[i - len(wires) + 1].source)
    ]
    rank = {n: i for i, n in enumerate(diagram.blocks)}
    first = min(range(0, len(ports), 2), key=lambda i: rank[split_last(ports[i])[0]])
    return ports[first:] + ports[:first]


def find_port_cycle(diagram: Diagram, among: set[str]) -> list[str] | None:
    """A cycle of direct-feedthrough ports among the blocks ``among``, as ``block.port`` names.

    The cycle alternates input and output ports: ``a.u -> a.y -> b.u -> b.y``
    means a.u feeds a.y through, a.y is wired to b.u, and so on back to a.u.
    """
    # Graph over ports: input -> output inside a block (feedthrough), output -> input via wires.
    succ: dict[str, list[str]] = {}
    for name in among:
        block = diagram.blocks[name]
        for out, deps in block.feedthrough_map.items():
            for inp in sorted(deps):
                succ.setdefault(f"{name}.{inp}", []).append(f"{name}.{out}")
    for c in diagram.connections:
        if c.source.block in among and c.target.block in among:
            succ.setdefault(str(c.source), []).append(str(c.target))

    def visit(root: str) -> list[str] | None:
        # Iterative depth-first search: diagrams may be deeper than Python's recursion limit.
        path, on_path = [root], {root}
        iterators = [iter(succ.get(root, ()))]
        while iterators:
            nxt = next(iterators[-1], None)
            if nxt is None:
                iterators.pop()
                done.add(path[-1])
                on_path.discard(path.pop())
            elif nxt in on_path:
                return path[path.index(nxt) :]
            elif nxt not in done:
                path.append(nxt)
                on_path.add(nxt)
                iterators.append(iter(succ.get(nxt, ())))
        return None

    done: set[str] = set()
    for node in sorted(succ):
        if node not in done:
            found = visit(node)
            if found:
                # Start at an input port of the block added first: "in -> out -> in ...".
                rank = {name: i for i, name in enumerate(diagram.blocks)}
                starts = [i for i, end in enumerate(found) if _is_input(diagram, end)]
                first = min(starts, key=lambda i: rank[split_last(found[i])[0]])
                return found[first:] + found[:first]
    return None


def _is_input(diagram: Diagram, end: str) -> bool:
    block, port = split_last(end)
    return any(p.name == port for p in diagram.blocks[block].input_ports)
