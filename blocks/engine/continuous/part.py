"""The continuous part of an execution plan: its blocks, their order and the solver's layout.

The solver's state vector ``y`` is every continuous state component of the
diagram, block by block in diagram order; its surface vector ``g`` every zero
crossing, likewise. The blocks evaluated at minor steps are the continuous
blocks and, upstream of their inputs, the stateless blocks without a sample
time (a source of t, a sum, a gain); sources that declare their switching
times (a step, a pulse) are held between those times, which end the solver's
steps; everything else a continuous block reads is a held output of a discrete
block, and the ticks at which such a block hits end the steps too
(:mod:`.step_ends`).
"""

from __future__ import annotations

from dataclasses import dataclass

from blocks.engine.continuous.step_ends import StepEnds, step_ends
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import BlockSlot, ExecutionPlan
from blocks.errors import DiagramError


@dataclass(frozen=True)
class ContinuousBlock:
    """One continuous block: where its state lies (flat, and in ``y``) and its surfaces in ``g``."""

    name: str
    index: int  # state index of the block
    state_offset: int  # first flat state component of the block
    y: range  # its continuous components in y
    g: range  # its surfaces in g


@dataclass(frozen=True)
class ContinuousPart:
    """What the solver integrates and what it evaluates between ticks.

    ``minor`` lists the blocks whose outputs are computed at each minor step, in
    schedule order; ``blocks`` the continuous blocks; ``y_index[i]`` the flat state
    component that ``y[i]`` is. ``sources`` are the sources with time events that
    the part reads, held between their switching times and computed again at each;
    ``ends`` the ticks at which a block whose held outputs the part reads hits.
    """

    minor: tuple[BlockSlot, ...]
    blocks: tuple[ContinuousBlock, ...]
    y_index: tuple[int, ...]
    surfaces: int
    sources: tuple[BlockSlot, ...]
    ends: StepEnds

    @property
    def size(self) -> int:
        """Continuous state components (the length of y)."""
        return len(self.y_index)

    def surface_name(self, i: int) -> str:
        """``block[j]``: which block's which surface g[i] is."""
        for b in self.blocks:
            if i in b.g:
                return f"{b.name}[{i - b.g.start}]"
        raise IndexError(i)

    def block_of_surface(self, i: int) -> str:
        """The block whose zero-crossing surface g[i] is."""
        for b in self.blocks:
            if i in b.g:
                return b.name
        raise IndexError(i)

    def block_of_y(self, i: int) -> str:
        """The block whose continuous state y[i] is."""
        for b in self.blocks:
            if i in b.y:
                return b.name
        raise IndexError(i)


def continuous_part(plan: ExecutionPlan) -> ContinuousPart | None:
    """The continuous part of ``plan``, or None when no block is continuous."""
    diagram = plan.diagram
    continuous = [n for n in diagram.blocks if diagram.blocks[n].is_continuous]
    if not continuous:
        return None
    offsets: list[int] = []
    total = 0
    for block in diagram.blocks.values():
        offsets.append(total)
        total += len(block.initial_state())
    blocks, y_index, ny, ng = [], [], 0, 0
    for name in continuous:
        block, slot = diagram.blocks[name], plan.slots[name]
        n, m = block.continuous_states, block.zero_crossing_count
        off = offsets[slot.index]
        blocks.append(ContinuousBlock(name, slot.index, off, range(ny, ny + n), range(ng, ng + m)))
        y_index.extend(range(off, off + n))
        ny, ng = ny + n, ng + m
    minor, sources, held = _what_the_part_reads(plan, set(continuous))
    ends = step_ends(plan, {plan.slots[n].index for n in held})
    return ContinuousPart(tuple(minor), tuple(blocks), tuple(y_index), ng, tuple(sources), ends)


def _what_the_part_reads(
    plan: ExecutionPlan, continuous: set[str]
) -> tuple[list[BlockSlot], list[BlockSlot], set[str]]:
    """What the continuous part reads: the blocks evaluated at minor steps (the continuous
    blocks and the stateless blocks without a sample time upstream of them), the sources
    held between their time events, and the names of the other blocks whose held outputs
    it reads."""
    diagram = plan.diagram
    by_slot = {s: slot.name for slot in plan.slots.values() for s in slot.outputs}
    needed = set(continuous)
    sources: set[str] = set()
    held: set[str] = set()
    todo = list(continuous)
    while todo:
        for driver_slot in plan.slots[todo.pop()].inputs:
            driver = by_slot[driver_slot]
            block = diagram.blocks[driver]
            if driver in needed:
                continue
            if _held_between_time_events(driver, block):
                sources.add(driver)
            elif _evaluated_between_ticks(block):
                needed.add(driver)
                todo.append(driver)
            else:
                held.add(driver)
    in_order = [plan.slots[n] for n in plan.order]
    return (
        [s for s in in_order if s.name in needed],
        [s for s in in_order if s.name in sources],
        held,
    )


def _evaluated_between_ticks(block) -> bool:
    """Whether a block's outputs follow its inputs between ticks (else they are held).

    An external input (an Inport) is held: the caller sets it between ticks, so each
    tick may change it, and each tick ends a step."""
    if block.is_continuous:
        return True
    return (
        block.sample_time is None
        and not block.has_state
        and block.rewindable
        and not getattr(block, "external", False)
        and not isinstance(block, Recorder)
    )


def _held_between_time_events(name: str, block) -> bool:
    """Whether a block is a source held between the switching times it declares.

    A block that declares time events must be such a source; DiagramError names one
    that cannot be (its outputs would change between its switches).
    """
    if not block.has_time_events:
        return False
    if block.input_ports or block.has_state or block.sample_time is not None:
        raise DiagramError(
            f"block {name!r} declares time events (has_time_events) but has "
            + ("inputs" if block.input_ports else "a state" if block.has_state else "a sample time")
            + "; only a source without inputs, state or sample time can switch at time events",
            block=name,
        )
    return block.rewindable
