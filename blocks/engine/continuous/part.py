"""The continuous part of an execution plan: its blocks, their order and the solver's layout.

The solver's state vector ``y`` is every continuous state component of the
diagram, block by block in diagram order; its surface vector ``g`` every zero
crossing, likewise. The blocks evaluated at minor steps are the continuous
blocks and, upstream of their inputs, the stateless blocks without a sample
time (a source of t, a sum, a gain): everything else a continuous block reads
is a held output of a discrete block.
"""

from __future__ import annotations

from dataclasses import dataclass

from blocks.engine.recorder import Recorder
from blocks.engine.schedule import BlockSlot, ExecutionPlan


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
    component that ``y[i]`` is.
    """

    minor: tuple[BlockSlot, ...]
    blocks: tuple[ContinuousBlock, ...]
    y_index: tuple[int, ...]
    surfaces: int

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
    minor = _minor_step_blocks(plan, set(continuous))
    return ContinuousPart(tuple(minor), tuple(blocks), tuple(y_index), ng)


def _minor_step_blocks(plan: ExecutionPlan, continuous: set[str]) -> list[BlockSlot]:
    """The continuous blocks and the stateless blocks without a sample time upstream of them."""
    diagram = plan.diagram
    by_slot = {s: slot.name for slot in plan.slots.values() for s in slot.outputs}
    needed = set(continuous)
    todo = list(continuous)
    while todo:
        for driver_slot in plan.slots[todo.pop()].inputs:
            driver = by_slot[driver_slot]
            block = diagram.blocks[driver]
            if driver in needed or not _evaluated_between_ticks(block):
                continue
            needed.add(driver)
            todo.append(driver)
    return [plan.slots[n] for n in plan.order if n in needed]


def _evaluated_between_ticks(block) -> bool:
    """Whether a block's outputs follow its inputs between ticks (else they are held)."""
    if block.is_continuous:
        return True
    return (
        block.sample_time is None
        and not block.has_state
        and block.rewindable
        and not isinstance(block, Recorder)
    )
