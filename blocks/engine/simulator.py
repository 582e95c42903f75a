"""The simulator: runs an execution plan tick by tick and owns the run state.

The run state (:class:`RunState`: the tick, every block's state and every
output slot's value) lives here and nowhere else, so a diagram can be run
again, advanced by single ticks (linearization), or run with many members at
once without copying blocks.
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from itertools import chain
from pathlib import Path

import numpy as np

from blocks.engine.backend import SCALAR, Backend, member_backend
from blocks.engine.continuous import ContinuousPart, SolverOptions, continuous_part
from blocks.engine.diagram import Diagram
from blocks.engine.engines import ENGINES, EngineChoice, EngineError, choose_engine
from blocks.engine.faults import block_failure, raise_non_finite
from blocks.engine.record_log import Consumer, RecordLog
from blocks.engine.results import Results, build_results
from blocks.engine.results_rows import RowStream
from blocks.engine.schedule import ExecutionPlan, compile_plan
from blocks.engine.subsystem import flatten
from blocks.errors import (
    BlockFailure,
    BlocksError,
    NothingRecordedWarning,
    SimulationError,
    StopRequested,
)

#: Ticks between two calls of the progress callback (and two checks for Ctrl-C's effects);
#: the compiled engine takes as many ticks as make about 0.1 s of work.
CHUNK_TICKS = 2000
#: Bytes of recorded rows the compiled engine fills per call of its loop, by default.
RECORD_BLOCK_BYTES = 32 * 2**20

Progress = Callable[[int, int], None]

#: The most ticks a run may have (10^15: years of computing at any speed); the diagram
#: file's loader checks durations against it at their line.
MAX_TICKS = 10**15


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
    engine
        ``auto`` (default), ``compiled``, ``python`` or ``interpreted``: see
        :mod:`blocks.engine.engines`. All give the same results.
    threads
        Threads over which the compiled engine spreads the members of a members
        run; by default ``$BLOCKS_THREADS``, else the cores the process may use.
    solver
        How the continuous states are integrated between ticks
        (:class:`~blocks.engine.continuous.SolverOptions`: method, rtol, atol, ...);
        used only by diagrams with continuous blocks.
    record_block_bytes
        The most bytes of recorded rows the compiled engine fills between two
        hand-overs to the logs (default 32 MiB): what a run whose rows are handed
        on (``run(consumers=...)``) holds of them at once.
    fused
        The former switch of the generated Python loop: True means
        ``engine="python"``, False ``engine="interpreted"``.
    """

    def __init__(
        self,
        diagram: Diagram,
        *,
        base_step: float | None = None,
        members: int | None = None,
        engine: str = "auto",
        fused: bool | None = None,
        threads: int | None = None,
        solver: SolverOptions | None = None,
        record_block_bytes: int = RECORD_BLOCK_BYTES,
    ) -> None:
        if fused is not None:
            engine = "python" if fused else "interpreted"
        if engine not in ENGINES:
            raise EngineError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
        declared = diagram.members()
        if members is not None and declared is not None and members != declared:
            raise SimulationError(
                f"members={members} was asked for, but the block parameters carry {declared}"
            )
        count = members if members is not None else declared
        self.backend: Backend = SCALAR if count is None else member_backend(count)
        #: What runs: the diagram with its subsystems flattened (blocks.engine.subsystem).
        self.diagram = diagram = flatten(diagram)
        self.plan: ExecutionPlan = compile_plan(diagram, self.backend, base_step)
        #: The continuous part (None for a discrete diagram) and how it is integrated.
        self.continuous: ContinuousPart | None = continuous_part(self.plan)
        self.solver_options = solver or SolverOptions()
        self._interval = None
        if self.continuous is not None:
            from blocks.engine.continuous.interval_solver import IntervalSolver

            self._interval = IntervalSolver(
                self.plan, self.continuous, self.solver_options, self.backend.members
            )
        self.engine_requested = engine
        #: Threads the compiled engine runs members on (None: $BLOCKS_THREADS, else the cores).
        self.threads = threads
        self.record_block_bytes = record_block_bytes
        self._choice: EngineChoice | None = None
        self._runner = None
        self._names = list(diagram.blocks)
        self._fingerprint: str | None = None

    @property
    def base_step(self) -> float:
        """The tick, in seconds."""
        return self.plan.base_step

    @property
    def engine(self) -> EngineChoice:
        """The engine runs use (chosen at the first run or advance)."""
        if self._choice is None:
            self.prepare(None)
        assert self._choice is not None
        return self._choice

    def prepare(self, n_ticks: int | None) -> EngineChoice:
        """Choose and build the engine for a run of ``n_ticks`` (None: not known)."""
        if self._choice is None:
            self._choice, self._runner = choose_engine(self, self.engine_requested, n_ticks)
        return self._choice

    @property
    def generated_source(self) -> str | None:
        """The source of the generated tick loop, or None when the interpreted loop runs."""
        self.engine  # noqa: B018 - chooses the engine
        return self._runner.source if self._runner is not None else None

    fused_source = generated_source

    @property
    def fingerprint(self) -> str:
        """The SHA-256 of the diagram this simulator runs (:meth:`Diagram.fingerprint`).

        Computed once, at the first run, and kept for every run after: the simulator
        runs the plan it compiled, and hashing a large diagram costs more than a
        compiled run of it.
        """
        if self._fingerprint is None:
            self._fingerprint = self.diagram.fingerprint()
        return self._fingerprint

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
        if duration / self.base_step > MAX_TICKS:
            raise SimulationError(
                f"a duration of {duration!r} s is more than {MAX_TICKS:.0e} ticks of "
                f"{self.base_step!r} s"
            )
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
        stream_to: Path | None = None,
        consumers: Mapping[str, Consumer] | None = None,
    ) -> Results:
        """Run from t = 0 to t = ``duration`` (s) and return what the recorders logged.

        A block that produces a non-finite value or raises stops the run with a
        :class:`SimulationError` naming the time and the block; its ``results``
        keep every row recorded before. Ctrl-C (KeyboardInterrupt) stops the run
        too and returns the results so far, marked ``interrupted``.

        With ``stream_to`` (a staging folder of
        :func:`~blocks.engine.results.replacing`), the recorders write their rows
        into rows files there as the run goes (:mod:`blocks.engine.results_rows`),
        so memory stays bounded by a chunk of ticks, and stopping the run leaves
        only the last chunk to write; the results map those files. A write that
        fails (a full disk) stops the run as a SimulationError, keeping the rows
        written before.

        ``consumers`` maps recorder names to functions that take their rows as the
        run goes instead of the results (:class:`~blocks.engine.record_log.RecordLog`'s
        ``consume``: ``consumers[name](t, rows)`` per chunk of ticks, each row once, in
        order, the last ones before the run returns or raises); those recorders' signals
        have no rows in the results.
        """
        state = self.initial_state()
        n_ticks = self.ticks_for(duration)
        logs = self._logs(stream_to, consumers or {})
        if not logs:
            warnings.warn(
                f"diagram {self.diagram.name!r} records no signal: the run keeps nothing "
                "(diagram.record('block.port', ...) records one)",
                NothingRecordedWarning,
                stacklevel=2,
            )
        choice = self.prepare(n_ticks)  # compiling is not the run's wall time
        metadata = (metadata or {}) | choice.metadata()
        self.reset_solver()
        started = _time.perf_counter()
        status = "completed"
        chunk = getattr(self._runner, "chunk", CHUNK_TICKS)
        try:
            try:
                while state.k < n_ticks:
                    with np.errstate(all="ignore"):  # non-finite values are caught per tick
                        self.advance(state, min(n_ticks, state.k + chunk), logs)
                    self._compact(logs, state)
                    if progress is not None:
                        progress(state.k, n_ticks)
            except MemoryError:
                t = state.k * self.base_step
                raise SimulationError(
                    f"t = {t:g} s: out of memory; the run stopped there, keeping the rows "
                    "recorded before",
                    time=t,
                ) from None
        except SimulationError as exc:
            exc.results = self._results(
                logs, started, "failed", metadata, duration, str(exc), stream_to
            )
            if progress is not None:  # the last word of the run, whatever ended it
                progress(state.k, n_ticks)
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
            if progress is not None:
                progress(state.k, n_ticks)
        return self._results(logs, started, status, metadata, duration, None, stream_to)

    def _logs(
        self, stream_to: Path | None, consumers: Mapping[str, Consumer]
    ) -> dict[str, RecordLog]:
        """A log per recorder; with ``stream_to``, each writing its rows files there; a
        recorder in ``consumers`` handing its rows to its consumer."""
        members = self.backend.members
        unknown = sorted(set(consumers) - set(self.plan.recorders))
        if unknown:
            raise SimulationError(
                f"rows handed on from {', '.join(unknown)}, which the diagram has no recorder "
                f"of (its recorders: {', '.join(self.plan.recorders) or 'none'})"
            )
        logs = {}
        for index, name in enumerate(self.plan.recorders):
            if name in consumers:
                logs[name] = RecordLog(step=self.base_step, consume=consumers[name])
                continue
            stream = None
            if stream_to is not None:
                width = sum(self.diagram.blocks[name].widths)
                shape = (width,) if members is None else (members, width)
                stream = RowStream.create(stream_to, index, shape)
            logs[name] = RecordLog(step=self.base_step, stream=stream)
        return logs

    def _compact(self, logs: dict[str, RecordLog], state: RunState) -> None:
        """Pack each log's new rows into arrays (8 bytes a component), or write them to disk."""
        for log in logs.values():
            try:
                log.compact(self.backend.members)
            except OSError as exc:
                t = (state.k - 1) * self.base_step
                reason = exc.strerror or str(exc)
                raise SimulationError(
                    f"t = {t:g} s: the recorded rows cannot be written ({reason}); the run "
                    "stopped there, keeping the rows written before",
                    time=t,
                ) from None

    def advance(self, state: RunState, k_end: int, logs: dict | None = None) -> None:
        """Advance ``state`` in place from its tick to tick ``k_end`` (exclusive).

        ``logs`` maps recorder names to :class:`RecordLog` (or lists) that their rows
        go to: ``(k, c0, c1, ...)``, the tick and the recorded components, signals in order.
        """
        self.engine  # noqa: B018 - chooses the engine
        if self._runner is None:
            self._advance_interpreted(state, k_end, logs)
            return
        self._runner.advance(state, k_end, logs)

    def sinks(self, logs: dict | None) -> list:
        """Per block index: where its recorder rows go (a log's append, or nowhere)."""
        sinks: list = [_DISCARD] * len(self._names)
        for name in self.plan.recorders:
            if logs is not None and name in logs:
                sinks[self.plan.slots[name].index] = logs[name]
        return sinks

    def replay_tick(self, state: RunState, logs: dict | None) -> None:
        """Run tick ``state.k`` again on the interpreted loop (every block can be rewound).

        It raises the tick's fault as the interpreted loop names it; if the tick
        passes (a fault of the generated code that Python does not have, such as a
        finite check whose sum overflowed), the run goes on after it.
        """
        _drop_rows(logs, state.k)
        self._advance_interpreted(state, state.k + 1, logs)

    def explain_guard(self, state: RunState, block: int, stage: str) -> None:
        """Run one traced block's stage of tick ``state.k`` again, so that it raises its error."""
        name = self._names[block]
        blk = self.diagram.blocks[name]
        slot = self.plan.slots[name]
        inputs = [state.values[i] for i in slot.inputs]
        t = state.k * self.base_step
        try:
            getattr(blk, stage)(t, state.states[block], inputs)
        except Exception as exc:
            raise self.block_failure(state.k, stage, block, exc) from exc
        raise self.block_failure(
            state.k, stage, block, RuntimeError("a fault condition of the block held")
        )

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
        interval = self._interval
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
                    self.raise_non_finite(k, tick, values, states)
                if interval is not None:
                    stage = "derivatives"
                    interval.advance(k, states, values, dt)
        except StopRequested as stop:  # a normal end after this tick's rows
            stop.block = stop.block or self.block_name(index)
            state.k = k + 1
            raise
        except BlocksError as exc:
            if isinstance(exc, SimulationError) and exc.time is not None:
                state.k = k
                raise
            raise self.block_failure(k, stage, index, exc) from exc
        except Exception as exc:  # a block's own code failed: name it, keep the cause
            raise self.block_failure(k, stage, index, exc) from exc
        state.k = k_end

    def step(self, state: RunState) -> None:
        """Advance ``state`` by one tick."""
        self.advance(state, state.k + 1)

    # -- faults -------------------------------------------------------------------------------

    def block_name(self, index: int) -> str:
        """The name of the block with state index ``index`` ("?" for -1)."""
        return self._names[index] if index >= 0 else "?"

    def block_failure(self, k: int, stage: str, index: int, exc: Exception) -> BlockFailure:
        """The error of block ``index`` failing in ``stage`` at tick ``k``."""
        return block_failure(k * self.base_step, k, stage, self.block_name(index), exc)

    def raise_non_finite(self, k: int, tick, values: list, states: list) -> None:
        """Name the first output port (in execution order), else state, that is not finite."""
        raise_non_finite(self.diagram, self.backend, k, k * self.base_step, tick, values, states)

    def reset_solver(self) -> None:
        """Make the continuous solver forget its step size, work and events.

        Every run starts so; an analysis that advances a saved state many times
        calls it before each advance, so that no step size carries over between them.
        """
        if self._interval is not None:
            self._interval.reset()
        if self._runner is not None and hasattr(self._runner, "reset_solver"):
            self._runner.reset_solver()

    def solver_metadata(self) -> dict | None:
        """The continuous solver's options, steps and events of the last run (None: none)."""
        if self._runner is not None and hasattr(self._runner, "solver_metadata"):
            return self._runner.solver_metadata()
        return self._interval.metadata() if self._interval is not None else None

    def integrate_interval(self, k: int, states: list, values: list) -> None:
        """Integrate the continuous states from tick ``k`` to ``k + 1`` (in place)."""
        if self._interval is not None:
            self._interval.advance(k, states, values, self.plan.base_step)

    def _results(
        self, logs, started, status, metadata, duration, error, stored_in: Path | None
    ) -> Results:
        solver = self.solver_metadata()
        if solver is not None:
            metadata = (metadata or {}) | {"solver": solver}
        _finish_all(logs, self.backend.members)
        return build_results(
            plan=self.plan,
            logs=logs,
            wall_time=_time.perf_counter() - started,
            status=status,
            duration=duration,
            metadata=metadata or {},
            error=error,
            diagram_sha256=self.fingerprint,
            stored_in=stored_in,
        )


class _Discard:
    """A log that keeps nothing: the recorder rows of a run that asked for none."""

    @staticmethod
    def append(row: object) -> None:
        del row


_DISCARD = _Discard()


def _finish_all(logs: dict[str, RecordLog], members: int | None) -> None:
    """Make every log's files whole before any is mapped (mapping may fail for lack of memory);
    a log that cannot write its last rows does not keep the others from finishing."""
    failed: BaseException | None = None
    for log in logs.values():
        try:
            log.finish(members)
        except (OSError, MemoryError) as exc:
            failed = failed or exc
    if failed is not None:
        raise failed


def _drop_rows(logs: dict[str, list] | None, k: int) -> None:
    """Remove the rows logged at tick ``k`` (before that tick is replayed)."""
    for log in (logs or {}).values():
        if hasattr(log, "drop_tick"):
            log.drop_tick(k)
            continue
        while log and log[-1][0] == k:
            log.pop()
