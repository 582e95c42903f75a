"""The ``python`` engine: a single run advanced by the generated Python loop of its trace.

Faults keep the interpreted semantics (see :mod:`blocks.engine.engines`): an
exception is re-raised naming the block that was computing, a non-finite value
is named from the tick's outputs and new states, a guard by running its block
alone again; the whole tick is run again on the interpreted loop only when every
block can be rewound, so a block with outside state (an FMU) is called once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from blocks.engine.flat_state import flat, unflat
from blocks.engine.trace.diagram_trace import DiagramTrace
from blocks.errors import SimulationError, StopRequested

if TYPE_CHECKING:
    from blocks.engine.simulator import RunState, Simulator


class PythonRunner:
    """Advances a single run with the generated Python loop of its trace."""

    def __init__(self, sim: Simulator, trace: DiagramTrace) -> None:
        from blocks.engine.trace.python_source import build_python_loop

        self.sim = sim
        self.trace = trace
        self.loop = build_python_loop(trace)
        blocks = list(sim.diagram.blocks.values())
        self.rewindable = all(b.rewindable for b in blocks)
        if trace.continuous is not None and sim._interval is not None:
            sim._interval.use_generated(trace.continuous)

    @property
    def source(self) -> str:
        return self.loop.source

    def advance(self, state: RunState, k_end: int, logs: dict | None) -> None:
        if self.sim.continuous is None:
            self._advance(state, k_end, logs)
            return
        # A hybrid diagram: each tick's generated code, then the solver up to the next tick.
        while state.k < k_end:
            k = state.k
            self._advance(state, k + 1, logs)
            self.sim.integrate_interval(k, state.states, state.values)

    def _advance(self, state: RunState, k_end: int, logs: dict | None) -> None:
        sim = self.sim
        sinks = sim.sinks(logs)
        dt = sim.plan.base_step
        while state.k < k_end:
            X, V, N = flat(state.states), flat(state.values), []
            try:
                k, fault = self.loop.run(state.k, k_end, dt, X, V, sinks, N)
            except Exception as exc:  # TickInterrupted, raised by the generated loop
                self._store(state, X, V)
                self._interrupted(state, exc, logs)
                raise AssertionError("unreachable") from exc
            self._store(state, X, V)
            state.k = k
            if fault == 0:
                continue
            if fault == -1:
                self._non_finite(state, k, N)
            elif self.rewindable:
                sim.replay_tick(state, logs)
            else:
                _program, guard = self.loop.guards[fault - 1]
                sim.explain_guard(state, guard.block, guard.stage)

    def _store(self, state: RunState, X: list, V: list) -> None:
        state.states = unflat(X, self.trace.state_widths)
        state.values = unflat(V, self.trace.value_widths)

    def _interrupted(self, state: RunState, exc: Exception, logs: dict | None) -> None:
        from blocks.engine.trace.python_source import TickInterrupted

        if not isinstance(exc, TickInterrupted):
            raise exc
        sim, cause, k = self.sim, exc.cause, exc.k
        state.k = k
        block = exc.at // 2 if exc.at >= 0 else -1
        stage = "update" if exc.at >= 0 and exc.at % 2 else "output"
        if isinstance(cause, StopRequested):
            cause.block = cause.block or sim.block_name(block)
            state.k = k + 1
            raise cause
        if not isinstance(cause, Exception):
            raise cause from exc  # KeyboardInterrupt, SystemExit: as they are
        if isinstance(cause, SimulationError) and cause.time is not None:
            raise cause
        if self.rewindable:
            sim.replay_tick(state, logs)
        raise sim.block_failure(k, stage, block, cause) from cause

    def _non_finite(self, state: RunState, k: int, pending: list) -> None:
        """Name a non-finite value of tick k from its outputs and new states, or carry on."""
        sim = self.sim
        new_flat = flat(state.states)
        for i, value in pending:
            new_flat[i] = value
        new_states = unflat(new_flat, self.trace.state_widths)
        sim.raise_non_finite(k, sim.plan.plan_at(k), state.values, new_states)
        state.states = new_states  # every value is finite: the check's sum overflowed
        state.k = k + 1
