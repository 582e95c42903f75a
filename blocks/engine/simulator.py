"""The simulator: runs an execution plan tick by tick and owns the run state.

The run state (:class:`RunState`: the tick, every block's state and every
output slot's value) lives here and nowhere else, so a diagram can be run
again, advanced by single ticks (linearization), or run with many members at
once without copying blocks.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from itertools import chain

import numpy as np

from blocks.engine.backend import SCALAR, Backend, member_backend
from blocks.engine.diagram import Diagram
from blocks.engine.fused import FusedPlan, TickInterrupted, build_fused, fusable
from blocks.engine.results import Results, build_results
from blocks.engine.schedule import ExecutionPlan, compile_plan
from blocks.errors import (
    BlockFailure,
    BlocksError,
    NonFiniteError,
    SimulationError,
    StopRequested,
)

#: Ticks between two calls of the progress callback (and two checks for Ctrl-C's effects).
CHUNK_TICKS = 2000

Progress = Callable[[int, int], None]


@dataclass
class RunState:
    """The values of a run at the start of tick ``k``: states and held outputs."""

    k: int
    states: list[tuple]
    values: list[tuple]


class Simulator:
    """Runs a diagram.

    Parameters
    ----------
    diagram
        The diagram to run; it is compiled once, here.
    base_step
        The tick in seconds; by default the largest step that divides every
        block's period.
    members
        The number of parameter sets run at once; by default the number the
        blocks' ``Members`` parameters carry, or a single run.
    fused
        Run a single-rate single run through the fused fast path
        (:mod:`blocks.engine.fused`); False keeps the interpreted loop. Both
        give the same results.
    """

    def __init__(
        self,
        diagram: Diagram,
        *,
        base_step: float | None = None,
        members: int | None = None,
        fused: bool = True,
    ) -> None:
        declared = diagram.members()
        if members is not None and declared is not None and members != declared:
            raise SimulationError(
                f"members={members} was asked for, but the block parameters carry {declared}"
            )
        count = members if members is not None else declared
        self.backend: Backend = SCALAR if count is None else member_backend(count)
        self.diagram = diagram
        self.plan: ExecutionPlan = compile_plan(diagram, self.backend, base_step)
        self._fused: FusedPlan | None = (
            build_fused(self.plan) if fused and fusable(self.plan) else None
        )

    @property
    def base_step(self) -> float:
        """The tick, in seconds."""
        return self.plan.base_step

    @property
    def fused_source(self) -> str | None:
        """The Python source of the fused loop, or None when the interpreted loop runs."""
        return self._fused.source if self._fused else None

    @property
    def members(self) -> int | None:
        """Members run at once, or None for a single run."""
        return self.backend.members

    # -- run state ----------------------------------------------------------------------------

    def initial_state(self) -> RunState:
        """The run state at tick 0: initial block states, initial outputs."""
        states: list[tuple] = []
        values: list[tuple] = []
        for block in self.diagram.blocks.values():
            states.append(tuple(block.initial_state()))
            values.extend(tuple(v) for v in block.initial_output())
        return RunState(0, states, values)

    def ticks_for(self, duration: float) -> int:
        """The number of ticks that cover ``duration`` seconds (the last tick at t = duration)."""
        if not (duration >= 0) or not math.isfinite(duration):
            raise SimulationError(f"the duration must be a non-negative number, got {duration!r}")
        n = round(duration / self.base_step)
        if abs(n * self.base_step - duration) > 1e-9 * max(1.0, duration):
            n = math.floor(duration / self.base_step)
        return n + 1

    # -- running ------------------------------------------------------------------------------

    def run(
        self,
        duration: float,
        *,
        progress: Progress | None = None,
        metadata: dict | None = None,
    ) -> Results:
        """Run from t = 0 to t = ``duration`` (s) and return what the recorders logged.

        A block that produces a non-finite value or raises stops the run with a
        :class:`SimulationError` naming the time and the block; its ``results``
        keep every row recorded before. Ctrl-C (KeyboardInterrupt) stops the run
        too and returns the results so far, marked ``interrupted``.
        """
        state = self.initial_state()
        n_ticks = self.ticks_for(duration)
        logs = {name: [] for name in self.plan.recorders}
        started = _time.perf_counter()
        status = "completed"
        try:
            while state.k < n_ticks:
                with np.errstate(all="ignore"):  # non-finite values are caught per tick
                    self.advance(state, min(n_ticks, state.k + CHUNK_TICKS), logs)
                if progress is not None:
                    progress(state.k, n_ticks)
        except SimulationError as exc:
            exc.results = self._results(logs, started, "failed", metadata, duration, str(exc))
            raise
        except KeyboardInterrupt:
            status = "interrupted"
        except StopRequested as stop:
            status = "stopped"
            metadata = (metadata or {}) | {
                "stopped_by": stop.block,
                "stop_reason": stop.reason,
                "stop_time": (state.k - 1) * self.base_step,
            }
        return self._results(logs, started, status, metadata, duration, None)

    def advance(self, state: RunState, k_end: int, logs: dict[str, list] | None = None) -> None:
        """Advance ``state`` in place from its tick to tick ``k_end`` (exclusive).

        ``logs`` maps recorder names to the lists their rows go to: ``(k, c0, c1, ...)``,
        the tick and the recorded components, signals in order.
        """
        if self._fused is None:
            self._advance_interpreted(state, k_end, logs)
            return
        sinks: list = [_DISCARD] * len(self.diagram.blocks)
        for name in self.plan.recorders:
            if logs is not None and name in logs:
                sinks[self.plan.slots[name].index] = logs[name]
        dt = self.plan.base_step
        while state.k < k_end:
            try:
                k = self._fused.run(state.k, k_end, state.states, state.values, sinks, dt)
            except TickInterrupted as stop:
                state.k = stop.k
                if not isinstance(stop.cause, Exception):
                    raise stop.cause from stop  # KeyboardInterrupt, SystemExit: as they are
                # Replay the tick on the interpreted loop, which names the block.
                _drop_rows(logs, stop.k)
                self._advance_interpreted(state, stop.k + 1, logs)
                raise self._block_failure(stop.k, "a fused tick", -1, stop.cause) from stop.cause
            state.k = k
            if k < k_end:
                # A non-finite value at tick k: the interpreted replay of the tick reports it
                # (or, if only the check's sum overflowed, carries on).
                _drop_rows(logs, k)
                self._advance_interpreted(state, k + 1, logs)

    def _advance_interpreted(
        self, state: RunState, k_end: int, logs: dict[str, list] | None = None
    ) -> None:
        plan = self.plan
        values, states = state.values, state.states
        dt = plan.base_step
        phases, startup = plan.phases, plan.startup
        n_phases, n_startup = len(phases), len(startup)
        recorder_logs = [None] * len(self.diagram.blocks)
        if logs is not None:
            for name in plan.recorders:
                recorder_logs[plan.slots[name].index] = logs[name]
        finite = self.backend.all_finite
        flat = chain.from_iterable
        k = state.k
        stage = "output"
        index = -1
        try:
            for k in range(state.k, k_end):
                tick = phases[k % n_phases] if k >= n_startup else startup[k]
                t = k * dt
                stage = "output"
                for index, output, get, lo, hi in tick.outputs:
                    values[lo:hi] = output(t, states[index], get(values))
                for index, get in tick.records:
                    log = recorder_logs[index]
                    if log is not None:
                        log.append((k, *chain.from_iterable(get(values))))
                stage = "update"
                for index, update, get in tick.updates:
                    states[index] = update(t, states[index], get(values))
                if not finite(sum(flat(values)) + sum(flat(states))):
                    self._raise_non_finite(k, tick, values, states)
        except StopRequested as stop:  # a normal end after this tick's rows
            stop.block = stop.block or self._block_name(index)
            state.k = k + 1
            raise
        except BlocksError as exc:
            if isinstance(exc, SimulationError) and exc.time is not None:
                state.k = k
                raise
            raise self._block_failure(k, stage, index, exc) from exc
        except Exception as exc:  # a block's own code failed: name it, keep the cause
            raise self._block_failure(k, stage, index, exc) from exc
        state.k = k_end

    def step(self, state: RunState) -> None:
        """Advance ``state`` by one tick."""
        self.advance(state, state.k + 1)

    # -- faults -------------------------------------------------------------------------------

    def _block_name(self, index: int) -> str:
        return list(self.diagram.blocks)[index] if index >= 0 else "?"

    def _block_failure(self, k: int, stage: str, index: int, exc: Exception) -> BlockFailure:
        name = self._block_name(index)
        t = k * self.base_step
        detail = str(exc) or type(exc).__name__
        if index < 0:  # the fused tick failed, its interpreted replay did not
            return BlockFailure(
                f"t = {t:.6g} s (tick {k}): the fused loop failed with {type(exc).__name__}: "
                f"{detail}, where the interpreted loop did not; a block probably returns "
                "outputs that do not match its declared ports (Simulator(..., fused=False) "
                "runs without the fused loop)",
                time=t,
            )
        return BlockFailure(
            f"t = {t:.6g} s (tick {k}): block {name!r} failed in {stage}(): "
            f"{type(exc).__name__}: {detail}",
            time=t,
            block=name,
        )

    def _raise_non_finite(self, k: int, tick, values: list, states: list) -> None:
        """Name the first output port (in execution order), else state, that is not finite."""
        t = k * self.base_step
        names = list(self.diagram.blocks)
        for index, _output, _get, lo, hi in tick.outputs:
            block = self.diagram.blocks[names[index]]
            for port, slot in zip(block.output_ports, range(lo, hi), strict=True):
                where = self._first_non_finite(values[slot])
                if where is not None:
                    raise NonFiniteError(
                        f"t = {t:.6g} s (tick {k}): block {names[index]!r} output "
                        f"{port.name}{where} is not finite; the run stopped there",
                        time=t,
                        block=names[index],
                        port=port.name,
                    )
        for index, _update, _get in tick.updates:
            where = self._first_non_finite(states[index])
            if where is not None:
                raise NonFiniteError(
                    f"t = {t:.6g} s (tick {k}): block {names[index]!r} state{where} is not "
                    "finite after its update; the run stopped there",
                    time=t,
                    block=names[index],
                    port="state",
                )
        # The sum overflowed although every component is finite: not a fault.

    def _first_non_finite(self, components: tuple) -> str | None:
        finite = self.backend.all_finite
        for i, comp in enumerate(components):
            if not finite(comp):
                if self.backend.members is None:
                    return f"[{i}] = {comp!r}"
                bad = int(np.flatnonzero(~np.isfinite(comp))[0])
                return f"[{i}] of member {bad} = {comp[bad]!r}"
        return None

    def _results(self, logs, started, status, metadata, duration, error) -> Results:
        return build_results(
            plan=self.plan,
            logs=logs,
            wall_time=_time.perf_counter() - started,
            status=status,
            duration=duration,
            metadata=metadata or {},
            error=error,
        )


class _Discard:
    """A log that keeps nothing: the recorder rows of a run that asked for none."""

    @staticmethod
    def append(row: object) -> None:
        del row


_DISCARD = _Discard()


def _drop_rows(logs: dict[str, list] | None, k: int) -> None:
    """Remove the rows logged at tick ``k`` (before that tick is replayed)."""
    for log in (logs or {}).values():
        while log and log[-1][0] == k:
            log.pop()
