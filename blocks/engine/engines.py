"""The engines that run a plan's ticks: generated Python and numba-compiled code.

``interpreted``
    :meth:`Simulator._advance_interpreted`: every block called through the tick plans.
``python``
    the traced tick programs as one generated Python function (single runs; blocks
    that cannot be traced are called from it as they are).
``compiled``
    the traced tick programs compiled by numba, the whole tick loop in machine
    code, members in parallel; every block must trace.
``auto``
    ``compiled`` where the diagram allows it and compiling pays (the program is in
    the cache already, or the run is long enough that the compile time is won
    back), else ``python`` for a single run, else ``interpreted``.

All engines give the same results (the generated code performs the blocks' own
floating-point operations in their order). Faults keep the interpreted
semantics: the run stops at the first tick with a non-finite value or an
exception and names the block. The compiled engine stops at the faulty tick and
runs that one tick again interpreted, which names the fault exactly — its
blocks are all traced, so all can be rewound. The python engine does that too
when every block can be rewound; otherwise (an FMU in the diagram) it names
the fault from what the tick computed, and never calls a block twice.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from blocks.engine.trace.diagram_trace import DiagramTrace, trace_plan
from blocks.errors import DiagramError, SimulationError, StopRequested

if TYPE_CHECKING:
    from blocks.engine.simulator import RunState, Simulator

ENGINES = ("auto", "compiled", "python", "interpreted")

#: Estimated cost of one traced node per tick and member in generated Python (s).
PYTHON_NODE_COST = 3e-8
#: Estimated first compile of a traced program: a fixed part and a part per node (s).
COMPILE_COST = (1.0, 2.5e-3)
#: Below this estimated cost (s) a run is not worth loading numba for, even from the cache.
MIN_COMPILED_COST = 0.5


def compute_threads() -> int:
    """Threads for the members of a compiled run: $BLOCKS_THREADS, else the usable cores."""
    configured = os.environ.get("BLOCKS_THREADS")
    if configured and configured.isdigit() and int(configured) > 0:
        return int(configured)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class EngineError(DiagramError):
    """The engine asked for cannot run this diagram (the message says which block and why)."""


@dataclass
class EngineChoice:
    """The engine a run uses, why, and what preparing it cost."""

    name: str
    note: str | None = None
    prepare_s: float = 0.0
    cache_hit: bool | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def metadata(self) -> dict[str, Any]:
        """What metadata.json records of the engine."""
        meta: dict[str, Any] = {"engine": self.name, "engine_prepare_s": self.prepare_s}
        if self.note:
            meta["engine_note"] = self.note
        if self.cache_hit is not None:
            meta["compile_cache_hit"] = self.cache_hit
        return meta


def choose_engine(sim: Simulator, requested: str, n_ticks: int | None) -> tuple[EngineChoice, Any]:
    """The engine for a run of ``n_ticks`` (None: unknown, e.g. single steps) and its runner."""
    if requested not in ENGINES:
        raise EngineError(f"engine must be one of {', '.join(ENGINES)}, got {requested!r}")
    if requested == "interpreted":
        return EngineChoice("interpreted"), None
    started = time.perf_counter()
    trace = trace_plan(sim.plan)
    members = sim.backend.members
    why_not = _why_not_compiled(trace) if requested != "python" else None
    if requested == "compiled":
        if why_not:
            raise EngineError(f"the compiled engine cannot run this diagram: {why_not}")
        return _compiled(sim, trace, started)
    if requested == "auto" and not why_not and _compiling_pays(sim, trace, n_ticks):
        return _compiled(sim, trace, started)
    note = None
    if requested == "auto" and why_not and n_ticks is not None:
        note = f"not compiled: {why_not}"
    if members is not None:
        return EngineChoice("interpreted", note, time.perf_counter() - started), None
    runner = PythonRunner(sim, trace)
    return EngineChoice("python", note, time.perf_counter() - started), runner


def _why_not_compiled(trace: DiagramTrace) -> str | None:
    if trace.opaque:
        name, reason = next(iter(trace.opaque.items()))
        more = len(trace.opaque) - 1
        also = f" (and {more} more block{'s' if more > 1 else ''})" if more else ""
        return f"block {name!r} cannot be traced: {reason}{also}"
    from blocks.engine.trace.numba_source import numba_available

    return numba_available()


def _compiling_pays(sim: Simulator, trace: DiagramTrace, n_ticks: int | None) -> bool:
    if n_ticks is None:
        return False
    from blocks.engine.trace.numba_source import is_cached

    nodes = sum(len(p.program.nodes) for p in trace.programs) / max(1, len(trace.programs))
    members = sim.backend.members or 1
    python_cost = PYTHON_NODE_COST * nodes * n_ticks * members * (20 if members > 1 else 1)
    compile_cost = COMPILE_COST[0] + COMPILE_COST[1] * nodes * len(trace.programs)
    if python_cost > compile_cost:
        return True
    return python_cost > MIN_COMPILED_COST and is_cached(trace)


def _compiled(sim: Simulator, trace: DiagramTrace, started: float) -> tuple[EngineChoice, Any]:
    from blocks.engine.trace.numba_source import build_compiled_loop

    loop = build_compiled_loop(trace)
    runner = CompiledRunner(sim, trace, loop)
    choice = EngineChoice("compiled", None, time.perf_counter() - started, loop.cache_hit)
    return choice, runner


def _flat(parts: list[tuple]) -> list:
    return [c for part in parts for c in part]


def _unflat(flat: list, widths: list[int]) -> list[tuple]:
    out, lo = [], 0
    for w in widths:
        out.append(tuple(flat[lo : lo + w]))
        lo += w
    return out


class PythonRunner:
    """Advances a single run with the generated Python loop of its trace."""

    def __init__(self, sim: Simulator, trace: DiagramTrace) -> None:
        from blocks.engine.trace.python_source import build_python_loop

        self.sim = sim
        self.trace = trace
        self.loop = build_python_loop(trace)
        blocks = list(sim.diagram.blocks.values())
        self.rewindable = all(b.rewindable for b in blocks)
        self.value_widths = [p.width for b in blocks for p in b.output_ports]
        self.state_widths = [len(b.initial_state()) for b in blocks]

    @property
    def source(self) -> str:
        return self.loop.source

    def advance(self, state: RunState, k_end: int, logs: dict | None) -> None:
        sim = self.sim
        sinks = sim.sinks(logs)
        dt = sim.plan.base_step
        while state.k < k_end:
            X, V, N = _flat(state.states), _flat(state.values), []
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
        state.states = _unflat(X, self.state_widths)
        state.values = _unflat(V, self.value_widths)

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
        new_flat = _flat(state.states)
        for i, value in pending:
            new_flat[i] = value
        new_states = _unflat(new_flat, self.state_widths)
        sim.raise_non_finite(k, sim.plan.plan_at(k), state.values, new_states)
        state.states = new_states  # every value is finite: the check's sum overflowed
        state.k = k + 1


class CompiledRunner:
    """Advances a run (single or members) with the numba-compiled loop of its trace."""

    def __init__(self, sim: Simulator, trace: DiagramTrace, loop: Any) -> None:
        self.sim = sim
        self.trace = trace
        self.loop = loop
        self.members = sim.backend.members
        blocks = list(sim.diagram.blocks.values())
        self.value_widths = [p.width for b in blocks for p in b.output_ports]
        self.state_widths = [len(b.initial_state()) for b in blocks]
        names = list(sim.diagram.blocks)
        self.recorders = [(r, names[r], sum(blocks[r].widths)) for r in loop.recorders]
        nodes = sum(len(p.program.nodes) for p in trace.programs) / max(1, len(trace.programs))
        # Ticks per call: about 0.1 s of work, so that Ctrl-C and progress stay responsive,
        # and record buffers of at most about 32 MB.
        row_bytes = 8 * (self.members or 1) * max(1, sum(w for _r, _n, w in self.recorders))
        work = 1e8 / (nodes * (self.members or 1))
        self.chunk = int(min(1_000_000, 32 * 2**20 / row_bytes, max(256, work)))
        self.chunk = max(1, self.chunk)

    @property
    def source(self) -> str:
        return self.loop.source

    def advance(self, state: RunState, k_end: int, logs: dict | None) -> None:
        sim = self.sim
        m = self.members or 1
        dt = sim.plan.base_step
        while state.k < k_end:
            k0, k1 = state.k, min(k_end, state.k + self.chunk)
            X0 = _array(state.states, m, self.trace.state_count)
            V0 = _array(state.values, m, self.trace.value_count)
            X, V, N = X0.copy(), V0.copy(), np.zeros_like(X0)
            records, counts, stop = self._buffers(k0, k1, m)
            threads = (sim.threads or compute_threads()) if self.members else 1
            self.loop.run(k0, k1, dt, X, V, N, records, counts, stop, threads)
            first = int(stop[:, 0].min())
            if first < k1 and m > 1 and not np.all(stop[:, 0] == first):
                # Members ran on past the first fault: run them all again up to it.
                X, V = X0.copy(), V0.copy()
                records, counts, stop = self._buffers(k0, first, m)
                self.loop.run(k0, first, dt, X, V, N, records, counts, stop, threads)
                counts[:] = counts.min(axis=0)
            self._keep(state, X, V, records, counts, logs, k0, first)
            state.k = first
            if first < k1:
                sim.replay_tick(state, logs)  # raises the fault, or carries on past a false alarm

    def _buffers(self, k0: int, k1: int, m: int) -> tuple[list, np.ndarray, np.ndarray]:
        plan = self.sim.plan
        records = []
        for _r, name, width in self.recorders:
            rows = _hits(plan, name, k0, k1)
            records.append(np.empty((m, len(rows), width)))  # every kept row is written
        counts = np.zeros((m, len(self.recorders)), dtype=np.int64)
        stop = np.zeros((m, 2), dtype=np.int64)
        return records, counts, stop

    def _keep(self, state, X, V, records, counts, logs, k0: int, k_stop: int) -> None:
        """Store the run state and hand the rows of ticks k0 .. k_stop - 1 to the logs."""
        if self.members is None:
            state.states = _unflat(X[0].tolist(), self.state_widths)
            state.values = _unflat(V[0].tolist(), self.value_widths)
        else:
            state.states = _unflat(list(X.T.copy()), self.state_widths)
            state.values = _unflat(list(V.T.copy()), self.value_widths)
        if logs is None:
            return
        plan = self.sim.plan
        for n, (_r, name, _width) in enumerate(self.recorders):
            if name not in logs:
                continue
            ticks = _hits(plan, name, k0, k_stop)
            rows = records[n][:, : len(ticks), :]
            log = logs[name]
            if hasattr(log, "add_block"):
                log.add_block(ticks, rows[0] if self.members is None else rows)
            elif self.members is None:
                log.extend((int(k), *row) for k, row in zip(ticks, rows[0].tolist(), strict=True))
            else:
                log.extend((int(k), *rows[:, i, :].T) for i, k in enumerate(ticks))


def _hits(plan: Any, name: str, k0: int, k1: int) -> np.ndarray:
    """The ticks in [k0, k1) at which block ``name`` hits."""
    slot = plan.slots[name]
    first = max(k0, slot.offset)
    first += (slot.offset - first) % slot.period
    return np.arange(first, k1, slot.period, dtype=np.int64)


def _array(parts: list[tuple], members: int, width: int) -> np.ndarray:
    out = np.empty((members, width))
    j = 0
    for part in parts:
        for comp in part:
            out[:, j] = comp
            j += 1
    return out


def warn_once(note: str | None) -> None:
    """Print an engine note on stderr (the CLI does this once per run)."""
    if note:
        print(f"blocks: {note}", file=sys.stderr)
