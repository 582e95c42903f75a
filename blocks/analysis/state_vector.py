"""The run state of a diagram as one flat vector, and back.

The simulator keeps a run's state as a list of per-block tuples
(:class:`~blocks.engine.simulator.RunState`). Linearization needs a vector:
:class:`StateLayout` fixes the order (blocks in diagram order, then each
block's components) and names every entry ``block.state[i]``. Outputs that a
block holds between its hits are state too when a linearization window starts
at a tick where that block does not hit (a multi-rate diagram started off its
hyperperiod's first tick): they are named ``block.port[i] (held)`` and come
after the block states.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from blocks.engine.simulator import RunState, Simulator
from blocks.errors import DiagramError


@dataclass(frozen=True)
class StateLayout:
    """Where each block's state lives in the flat vector, and which held outputs follow.

    ``blocks`` lists (block name, number of state components) in diagram order;
    ``held`` lists (value slot, width, ``block.port``) of the held outputs.
    """

    blocks: tuple[tuple[str, int], ...]
    held: tuple[tuple[int, int, str], ...] = ()

    @property
    def size(self) -> int:
        """Length of the flat vector."""
        return sum(w for _, w in self.blocks) + sum(w for _, w, _ in self.held)

    @property
    def names(self) -> list[str]:
        """``block.state[i]`` for each block state, then ``block.port[i] (held)``."""
        names = [f"{b}.state[{i}]" for b, w in self.blocks for i in range(w)]
        names += [f"{sig}[{i}] (held)" for _, w, sig in self.held for i in range(w)]
        return names

    def flatten(self, state: RunState) -> np.ndarray:
        """The flat vector of ``state``, as floats."""
        parts = [float(c) for s in state.states for c in s]
        parts += [float(c) for slot, _, _ in self.held for c in state.values[slot]]
        return np.asarray(parts, dtype=float)

    def unflatten(self, vector: Sequence[float], like: RunState) -> RunState:
        """A new run state: ``like`` with its block states and held outputs from ``vector``."""
        entries = [float(v) for v in vector]
        if len(entries) != self.size:
            raise DiagramError(
                f"a state vector of {self.size} entries was expected, got {len(entries)}"
            )
        states, pos = [], 0
        for _, width in self.blocks:
            states.append(tuple(entries[pos : pos + width]))
            pos += width
        values = list(like.values)
        for slot, width, _ in self.held:
            values[slot] = tuple(entries[pos : pos + width])
            pos += width
        return RunState(like.k, states, values)


def layout_for(simulator: Simulator, k: int) -> StateLayout:
    """The layout of ``simulator``'s run states for a window that starts at tick ``k``."""
    plan = simulator.plan
    diagram = simulator.diagram
    blocks = tuple((name, len(b.initial_state())) for name, b in diagram.blocks.items())
    hitting = {row[0] for row in plan.plan_at(k).outputs}
    held = []
    for name, slot in plan.slots.items():
        if slot.index in hitting:
            continue
        for port, index in zip(slot.block.output_ports, slot.outputs, strict=True):
            held.append((index, port.width, f"{name}.{port.name}"))
    return StateLayout(blocks, tuple(held))


def copy_state(state: RunState) -> RunState:
    """An independent copy (the tuples inside are immutable, the lists are not)."""
    return RunState(state.k, list(state.states), list(state.values))
