"""Where a selection of blocks is linearized: a time, the states, and the inputs there.

An operating point is the diagram's run state at a tick (every block's state
and held outputs, :class:`~blocks.engine.simulator.RunState`) and the values of
the selection's inputs at that tick: what the blocks driving them computed
during the tick, before the selection's blocks update. It is found

* from **the run** at time t (:func:`operating_point_at`): the diagram is run
  from its initial state to the tick nearest t, and that tick's outputs are
  computed once (the same ticks a run computes, every block called once per
  tick, so an FMU elsewhere in the diagram runs as in any run);
* **given**: any of its states and inputs replaced (:meth:`OperatingPoint.replaced`);
* by **trim** (:mod:`blocks.analysis.trim`): states and inputs where the
  updates (or the derivatives) vanish, for given targets.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from blocks.analysis.analysis_point import run_window
from blocks.analysis.errors import LinearizationError
from blocks.analysis.selection import Selection
from blocks.analysis.state_vector import copy_state
from blocks.engine.simulator import RunState, Simulator
from blocks.errors import SimulationError


@dataclass(frozen=True)
class OperatingPoint:
    """A point to linearize a selection at.

    ``run`` is the run state at the start of tick ``tick`` (t = ``time`` s);
    ``inputs`` the selection's input components at that tick; ``source`` says in
    words where the point comes from (``the run``, ``the initial state``, ``trim``, ...).
    """

    tick: int
    time: float
    run: RunState
    inputs: np.ndarray
    source: str

    def flat_states(self) -> list[float]:
        """Every block's state, end to end (the engine's flat state vector)."""
        return [float(c) for s in self.run.states for c in s]

    def held(self) -> list[float]:
        """Every output slot's value at the start of the tick, end to end."""
        return [float(c) for v in self.run.values for c in v]

    def states_of(self, selection: Selection) -> np.ndarray:
        """The kept states of ``selection`` at this point."""
        flat = self.flat_states()
        return np.array([flat[i] for i in selection.states])

    def replaced(
        self,
        selection: Selection,
        states: Mapping[int, float] | None = None,
        inputs: Mapping[int, float] | None = None,
        source: str | None = None,
    ) -> OperatingPoint:
        """This point with kept states (by position in ``selection.states``) and inputs
        (by component) replaced."""
        run = copy_state(self.run)
        if states:
            flat = self.flat_states()
            for position, value in states.items():
                flat[selection.states[position]] = float(value)
            offsets = [*selection.state_offset, len(flat)]
            run.states = [tuple(flat[offsets[b] : offsets[b + 1]]) for b in range(len(run.states))]
        u = self.inputs.copy()
        for k, value in (inputs or {}).items():
            u[k] = float(value)
        return replace(self, run=run, inputs=u, source=source or self.source)


def operating_point_at(sim: Simulator, selection: Selection, at: float) -> OperatingPoint:
    """The point of ``sim``'s run at time ``at`` (s, the nearest tick) for ``selection``.

    SimulationError when ``at`` is not a time of the run or the run fails on the
    way (naming the time and block); LinearizationError when a sampled block of
    the selection does not hit at that tick.
    """
    if sim.members is not None:
        raise LinearizationError(
            f"linearization needs a single run; the diagram carries {sim.members} members "
            "(give each parameter one value)"
        )
    if not (at >= 0) or not math.isfinite(at):
        raise SimulationError(f"the time to linearize at must be >= 0 s, got {at!r}")
    k = round(at / sim.base_step)
    if not selection.hits_at(k):
        period = selection.period_ticks * sim.base_step
        offset = selection.offset_ticks * sim.base_step
        raise LinearizationError(
            f"t = {k * sim.base_step:g} s is not a sample of {selection.label} (every "
            f"{period:g} s from {offset:g} s): linearize at one of its samples"
        )
    run = sim.initial_state()
    sim.advance(run, k)
    start = copy_state(run)
    after_outputs = list(run.values)

    def seen(tick: int, index: int, values: list) -> None:
        after_outputs[:] = values

    run_window(sim, run, k + 1, seen)
    inputs = [
        float(c)
        for ref in selection.inputs
        for c in after_outputs[sim.plan.slot_of(ref.source)][: ref.width]
    ]
    when = "the initial state" if k == 0 else "the run"
    return OperatingPoint(k, k * sim.base_step, start, np.array(inputs, dtype=float), when)
