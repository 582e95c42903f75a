"""The continuous part's functions computed by calling its blocks: the reference semantics.

``rhs(t, y, args, out)`` and ``crossings(t, y, args, out)`` have the solver's
signature (:mod:`blocks.engine.solver`); ``args`` is ``(states, values)``, the
run's states per block and held outputs per slot, which they read and never
change. In a members run ``y`` holds the members of each component side by side
(component-major), so the solver sees one flat vector either way.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from blocks.engine.continuous.part import ContinuousPart
from blocks.engine.schedule import ExecutionPlan


class InterpretedFunctions:
    """The right-hand side, surfaces and event handler of a continuous part, block by block."""

    def __init__(self, plan: ExecutionPlan, part: ContinuousPart, members: int | None) -> None:
        self.plan = plan
        self.part = part
        self.members = members
        blocks = plan.diagram.blocks
        #: The block being computed (to name it when it raises) and its stage.
        self.current: tuple[int, str] = (-1, "derivatives")
        self._minor = [
            (slot.index, blocks[slot.name], slot.inputs, slot.outputs.start, slot.outputs.stop)
            for slot in part.minor
            if blocks[slot.name].output_ports
        ]
        self._continuous = [(b, blocks[b.name], plan.slots[b.name].inputs) for b in part.blocks]
        self._sources = [
            (slot.index, blocks[slot.name], slot.outputs.start, slot.outputs.stop)
            for slot in part.sources
        ]

    # -- the state vector y ------------------------------------------------------------------

    def components(self, y: np.ndarray) -> list[Any]:
        """The components of ``y`` as the blocks see them: floats, or arrays of members."""
        if self.members is None:
            return y.tolist()
        return list(y.reshape(-1, self.members))

    def gather(self, states: Sequence[tuple]) -> np.ndarray:
        """The flat y of the run's ``states``."""
        m = self.members or 1
        y = np.empty(self.part.size * m)
        for b, _block, _inputs in self._continuous:
            for i, comp in zip(b.y, states[b.index], strict=False):
                y[i * m : (i + 1) * m] = comp
        return y

    def scatter(self, y: np.ndarray, states: list[tuple]) -> None:
        """Write y back into the run's ``states`` (the discrete components are kept)."""
        comps = self.components(y)
        for b, block, _inputs in self._continuous:
            old = states[b.index]
            states[b.index] = (*comps[b.y.start : b.y.stop], *old[block.continuous_states :])

    # -- evaluation --------------------------------------------------------------------------

    def evaluate(self, t: float, y: np.ndarray, args: tuple) -> tuple[list, list]:
        """States with ``y`` in them and every minor-step block's outputs at time ``t``."""
        states, values = args
        states = list(states)
        self.scatter(y, states)
        values = list(values)
        for index, block, inputs, lo, hi in self._minor:
            self.current = (index, "output")
            values[lo:hi] = block.output(t, states[index], [values[i] for i in inputs])
        return states, values

    def time_sources(self, t: float, y: np.ndarray, args: tuple) -> None:
        """The held sources' outputs at time ``t`` into the values of ``args`` (in place)."""
        states, values = args
        for index, block, lo, hi in self._sources:
            self.current = (index, "output")
            values[lo:hi] = block.output(t, states[index], [])

    def rhs(self, t: float, y: np.ndarray, args: tuple, out: np.ndarray) -> None:
        """dy/dt at time ``t`` into ``out``."""
        states, values = self.evaluate(t, y, args)
        m = self.members or 1
        for b, block, inputs in self._continuous:
            if not b.y:
                continue
            self.current = (b.index, "derivatives")
            d = block.derivatives(t, states[b.index], [values[i] for i in inputs])
            for i, comp in zip(b.y, d, strict=True):
                out[i * m : (i + 1) * m] = comp

    def crossings(self, t: float, y: np.ndarray, args: tuple, out: np.ndarray) -> None:
        """The surfaces at time ``t`` into ``out``."""
        if not self.part.surfaces:
            return
        states, values = self.evaluate(t, y, args)
        m = self.members or 1
        for b, block, inputs in self._continuous:
            if not b.g:
                continue
            self.current = (b.index, "zero_crossings")
            g = block.zero_crossings(t, states[b.index], [values[i] for i in inputs])
            for i, comp in zip(b.g, g, strict=True):
                out[i * m : (i + 1) * m] = comp

    def on_crossing(self, t: float, y: np.ndarray, args: tuple, crossed: np.ndarray) -> list:
        """The states after the event at ``t``: the run's states with the blocks' resets applied."""
        states, values = self.evaluate(t, y, args)
        m = self.members or 1
        for b, block, inputs in self._continuous:
            part = crossed[b.g.start * m : b.g.stop * m]
            if not b.g or not np.any(part):
                continue
            self.current = (b.index, "on_crossing")
            flags = part.tolist() if self.members is None else list(part.reshape(-1, m))
            new = block.on_crossing(t, states[b.index], [values[i] for i in inputs], flags)
            states[b.index] = tuple(new)
        return states
