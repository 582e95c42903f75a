"""Tracing the continuous part: its right-hand side, surfaces, event handler and held sources.

Each is one program over the same leaves as a tick's (``time``, ``state`` by
flat index, ``held`` by value index, constants) and, for the event handler, the
event flags (``arg`` i: crossed[i]). The blocks evaluated at minor steps compute
their outputs in schedule order, as at a tick, then the continuous blocks give
their derivatives, surfaces or new states. The programs are
:class:`~.diagram_trace.TickProgram` s whose ``state_writes`` are the results:
(y index, node) for the right-hand side, (g index, node) for the surfaces,
(flat state index, node) for the event handler and (flat value index, node)
for the held sources' outputs at a time event.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from blocks.engine.continuous.part import ContinuousPart
from blocks.engine.schedule import ExecutionPlan
from blocks.engine.trace.diagram_trace import Layout, TickProgram, node_of, port_values
from blocks.engine.trace.tracer import Recording, TracingError


@dataclass
class ContinuousPrograms:
    """The traced right-hand side, surfaces and event handler of a continuous part."""

    part: ContinuousPart
    rhs: TickProgram
    crossings: TickProgram
    events: TickProgram
    sources: TickProgram

    @property
    def programs(self) -> list[TickProgram]:
        """The four programs, in the order their constants are numbered."""
        return [self.rhs, self.crossings, self.events, self.sources]


def trace_continuous(plan: ExecutionPlan, part: ContinuousPart) -> ContinuousPrograms:
    """Trace the four functions of ``part``; TracingError names a block that does not trace."""
    return ContinuousPrograms(
        part,
        _trace(plan, part, "derivatives"),
        _trace(plan, part, "zero_crossings"),
        _trace(plan, part, "on_crossing"),
        _trace_sources(plan, part),
    )


def _trace_sources(plan: ExecutionPlan, part: ContinuousPart) -> TickProgram:
    """The held sources' outputs at a time: (flat value index, node) writes."""
    layout = Layout.of(plan)
    rec = Recording()
    t = rec.leaf("time", None)
    program = TickProgram(active=tuple(s.name for s in part.sources), program=rec.program)
    results: list[tuple[int, int]] = []
    for slot in part.sources:
        block = plan.diagram.blocks[slot.name]
        rec.block, rec.stage = slot.index, "output"
        out = _call(block, slot.name, "output", t, (), ())
        ports = layout.output_components(slot.name)
        for port, comps, values in zip(block.output_ports, ports, out, strict=True):
            if len(values) != port.width:
                raise TracingError(f"block {slot.name!r}: output {port.name} has the wrong width")
            results += [(j, node_of(rec, v)) for j, v in zip(comps, values, strict=True)]
    program.state_writes = results
    program.new_states = [(-1, [n for _, n in results])]
    program.checked = [n for _, n in results]
    return program


def _trace(plan: ExecutionPlan, part: ContinuousPart, stage: str) -> TickProgram:
    diagram = plan.diagram
    layout = Layout.of(plan)
    rec = Recording()
    t = rec.leaf("time", None)
    current: dict[int, Any] = {}

    def value(j: int) -> Any:
        if j not in current:
            current[j] = rec.leaf("held", j)
        return current[j]

    def state_of(index: int, name: str) -> tuple:
        n = len(diagram.blocks[name].initial_state())
        return tuple(rec.leaf("state", layout.state_offset[index] + i) for i in range(n))

    def inputs_of(name: str) -> tuple:
        return port_values(layout.input_components(name), value)

    program = TickProgram(active=tuple(s.name for s in part.minor), program=rec.program)
    for slot in part.minor:
        block = diagram.blocks[slot.name]
        if not block.output_ports:
            continue
        rec.block, rec.stage = slot.index, "output"
        state = state_of(slot.index, slot.name)
        out = _call(block, slot.name, "output", t, state, inputs_of(slot.name))
        ports = layout.output_components(slot.name)
        for port, comps, values in zip(block.output_ports, ports, out, strict=True):
            if len(values) != port.width:
                raise TracingError(f"block {slot.name!r}: output {port.name} has the wrong width")
            current.update(zip(comps, values, strict=True))
    results: list[tuple[int, int]] = []
    for b in part.blocks:
        block = diagram.blocks[b.name]
        rec.block, rec.stage = b.index, stage
        args: tuple = (t, state_of(b.index, b.name), inputs_of(b.name))
        if stage == "derivatives":
            if not b.y:
                continue
            targets = list(b.y)
        elif stage == "zero_crossings":
            if not b.g:
                continue
            targets = list(b.g)
        else:
            if not b.g:
                continue
            args = (*args, tuple(rec.leaf("arg", i) for i in b.g))
            targets = list(range(b.state_offset, b.state_offset + len(block.initial_state())))
        out = tuple(_call(block, b.name, stage, *args))
        if len(out) != len(targets):
            raise TracingError(
                f"block {b.name!r}: {stage}() returned {len(out)} values, not {len(targets)}"
            )
        results += [(i, node_of(rec, v)) for i, v in zip(targets, out, strict=True)]
    program.state_writes = results
    program.new_states = [(-1, [n for _, n in results])]
    program.checked = [n for _, n in results]
    return program


def _call(block: Any, name: str, stage: str, *args: Any) -> Any:
    if not block.traceable or not block.rewindable:
        raise TracingError(f"block {name!r} runs code that is not traced")
    try:
        return getattr(block, stage)(*args)
    except TracingError as exc:
        raise TracingError(f"block {name!r}: {stage}(): {exc}") from exc
    except Exception as exc:
        raise TracingError(f"block {name!r}: {stage}() failed on traced values: {exc}") from exc
