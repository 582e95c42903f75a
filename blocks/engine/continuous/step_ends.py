"""The ticks at which the solver must end a step: where what the continuous part reads may change.

Between ticks the continuous part reads the held outputs of blocks that are not
evaluated at its minor steps (a sampled controller, a block with a discrete
state at the base rate). Such an output changes only at a tick where its block
hits, so those ticks, and only those, must be ends of the solver's steps; at
every other tick the solver's step goes on, and the state at the tick comes
from the step's dense output. Which blocks hit at which tick is the plan's
schedule (one tick plan per start-up tick and per phase of the hyperperiod), so
the ticks are known once, when the run is built, as a table that
:func:`blocks.engine.continuous.interval.next_end_tick` reads.

The time events of held sources (:attr:`blocks.Block.has_time_events`) and the
continuous blocks' own ``update`` at a tick (a reset) are not in this table:
the first are ends the solver takes from the sources themselves, the second a
change the run sees when it happens (:mod:`.interval_solver`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from blocks.engine.schedule import ExecutionPlan, TickPlan


@dataclass(frozen=True)
class StepEnds:
    """Per start-up tick and per phase of the hyperperiod: whether a step ends there."""

    startup: tuple[bool, ...]
    phases: tuple[bool, ...]

    def table(self) -> np.ndarray:
        """The int64 table of ``next_end_tick``: start-up ticks, then phases.

        Entry k < len(startup): the first start-up tick >= k that ends a step (-1: none
        in the start-up); entry len(startup) + r: how many ticks after a tick of phase r
        the next end is (0: that tick; -1: no phase ends a step).
        """
        n_startup, n_phases = len(self.startup), len(self.phases)
        table = np.full(n_startup + n_phases, -1, dtype=np.int64)
        following = -1
        for k in range(n_startup - 1, -1, -1):
            if self.startup[k]:
                following = k
            table[k] = following
        if any(self.phases):
            distance = 0
            for r in range(2 * n_phases - 1, -1, -1):  # twice round: the wrap-around
                distance = 0 if self.phases[r % n_phases] else distance + 1
                if r < n_phases:
                    table[n_startup + r] = distance
        return table

    @property
    def every_tick(self) -> bool:
        """Whether every tick ends a step (as every tick of a sampled diagram does)."""
        return all(self.startup) and all(self.phases)


def step_ends(plan: ExecutionPlan, held: set[int]) -> StepEnds:
    """The ticks of ``plan`` at which one of the blocks ``held`` (state indices) hits."""

    def hits(tick: TickPlan) -> bool:
        return any(row[0] in held for row in tick.outputs)

    return StepEnds(tuple(hits(t) for t in plan.startup), tuple(hits(t) for t in plan.phases))
