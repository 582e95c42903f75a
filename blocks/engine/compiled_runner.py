"""The ``compiled`` engine: a run advanced by the numba-compiled loop of its trace.

Members are independent runs of the one compiled loop, spread over threads. At
the first faulty tick (of any member) the run stops with every member at the
start of that tick and runs the tick again on the interpreted loop, which names
the fault exactly as an interpreted run does; every block of a compiled run is
traced, so every block can be rewound.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from blocks.engine.flat_state import as_array, unflat
from blocks.engine.trace.diagram_trace import DiagramTrace

if TYPE_CHECKING:
    from blocks.engine.simulator import RunState, Simulator


def compute_threads() -> int:
    """Threads for the members of a compiled run: $BLOCKS_THREADS, else the usable cores."""
    configured = os.environ.get("BLOCKS_THREADS")
    if configured and configured.isdigit() and int(configured) > 0:
        return int(configured)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class CompiledRunner:
    """Advances a run (single or members) with the numba-compiled loop of its trace."""

    def __init__(self, sim: Simulator, trace: DiagramTrace, loop: Any) -> None:
        self.sim = sim
        self.trace = trace
        self.loop = loop
        self.members = sim.backend.members
        blocks = list(sim.diagram.blocks.values())
        names = list(sim.diagram.blocks)
        self.recorders = [(r, names[r], sum(blocks[r].widths)) for r in loop.recorders]
        nodes = sum(len(p.program.nodes) for p in trace.programs) / max(1, len(trace.programs))
        # Ticks per call: about 0.1 s of work, so that Ctrl-C and progress stay responsive,
        # and record buffers of at most sim.record_block_bytes (32 MB by default).
        row_bytes = 8 * (self.members or 1) * max(1, sum(w for _r, _n, w in self.recorders))
        work = 1e8 / (nodes * (self.members or 1))
        buffered = sim.record_block_bytes / row_bytes
        self.chunk = max(1, int(min(1_000_000, buffered, max(256, work))))
        self._solver: tuple = ()
        self.reset_solver()

    #: Events each member may keep per call of the compiled loop (all are counted).
    EVENTS_PER_CALL = 4096

    def reset_solver(self) -> None:
        """A run starts: fresh step sizes, counts and events of the continuous solver."""
        from blocks.engine.trace.numba_source import solver_buffers

        sim = self.sim
        m = self.members or 1
        self._solver = solver_buffers(self.trace, m, self.EVENTS_PER_CALL, sim.solver_options)
        if self._solver and sim.solver_options.method == "rk4":
            self._solver[0][:] = sim.solver_options.step or sim.plan.base_step
        self._events: list[tuple[float, int, float, int]] = []  # t, surface, direction, member
        self._event_count = 0

    def _collect_events(self) -> None:
        if not self._solver:
            return
        EV, EVC = self._solver[2], self._solver[3]
        for member in range(EV.shape[0]):
            n = int(EVC[member, 0])
            self._event_count += n
            kept = min(n, EV.shape[1])
            self._events += [(*map(float, row), member) for row in EV[member, :kept]]
        EVC[:] = 0

    def solver_metadata(self) -> dict | None:
        """The solver's options, counts and events of the run so far (None: no solver)."""
        if not self._solver:
            return None
        from blocks.engine.continuous.interval_solver import solver_metadata

        stats = self._solver[1][:, :4].sum(axis=0)
        interval = getattr(self.sim, "_interval", None)
        if interval is not None:  # the ticks replayed interpreted did their part of the work
            stats = stats + interval.stats[:4]
        events = [
            (t, int(i), d, member if self.members is not None else None)
            for t, i, d, member in sorted(self._events, key=lambda e: (e[3], e[0]))
        ]
        part = self.trace.continuous.part
        options = self.sim.solver_options
        return solver_metadata(options, part, stats, self._event_count, events)

    @property
    def source(self) -> str:
        return self.loop.source

    def _time_events(self, k0: int, k1: int) -> int:
        """Put the time events of ticks k0..k1 into the solver's table; the chunk's end.

        A chunk whose table would hold more than ``MAX_TIME_EVENTS`` switches is cut
        short (to one tick at the least).
        """
        if not self._solver or not self.trace.continuous.part.sources:
            return k1
        from blocks.engine.continuous.time_events import time_event_table

        dt = self.sim.plan.base_step
        blocks = self.sim.diagram.blocks
        sources = [(s.name, blocks[s.name]) for s in self.trace.continuous.part.sources]
        table, reached = time_event_table(
            sources, k0 * dt, k1 * dt, complete_to=(k0 + 1) * dt, limit=MAX_TIME_EVENTS
        )
        self._solver = (*self._solver[:9], table)
        if reached >= k1 * dt:
            return k1
        k = int(reached // dt)
        while k * dt > reached:
            k -= 1
        return max(k0 + 1, k)

    def advance(self, state: RunState, k_end: int, logs: dict | None) -> None:
        sim = self.sim
        m = self.members or 1
        dt = sim.plan.base_step
        while state.k < k_end:
            k0 = state.k
            k1 = self._time_events(k0, min(k_end, state.k + self.chunk))
            X0 = as_array(state.states, m, self.trace.state_count)
            V0 = as_array(state.values, m, self.trace.value_count)
            X, V, N = X0.copy(), V0.copy(), np.zeros_like(X0)
            hits, records, counts, stop = self._buffers(k0, k1, m)
            threads = (sim.threads or compute_threads()) if self.members else 1
            saved = tuple(self._solver[i].copy() for i in _CARRIED) if self._solver else ()
            self.loop.run(k0, k1, dt, X, V, N, records, counts, stop, threads, self._solver)
            first = int(stop[:, 0].min())
            if first < k1 and m > 1 and not np.all(stop[:, 0] == first):
                # Members ran on past the first fault: run them all again up to it.
                X, V = X0.copy(), V0.copy()
                if self._solver:
                    for i, array in zip(_CARRIED, saved, strict=True):
                        self._solver[i][:] = array
                    self._solver[3][:] = 0
                hits, records, counts, stop = self._buffers(k0, first, m)
                self.loop.run(k0, first, dt, X, V, N, records, counts, stop, threads, self._solver)
            self._collect_events()
            self._keep(state, X, V, hits, records, logs, first)
            state.k = first
            if first < k1:
                self._hand_to_replay(stop, first, state)
                sim.replay_tick(state, logs)  # raises the fault, or carries on past a false alarm
                self._take_from_replay()

    def _hand_to_replay(self, stop: np.ndarray, k: int, state: RunState) -> None:
        """The interpreted replay of tick k starts its interval as the compiled one began.

        With the compiled step size (of the first member that stopped) and every
        member's event memory (masks, event times: ``blocks.engine.continuous.interval``).
        """
        interval = getattr(self.sim, "_interval", None)
        if interval is None or not self._solver:
            return
        member = int(np.flatnonzero(stop[:, 0] == k)[0])
        interval.h = float(self._solver[0][member])
        EM = self._solver[4]  # (members, rows, surfaces); interpreted: surface-major columns
        interval.event_memory[:] = EM.transpose(1, 2, 0).reshape(interval.event_memory.shape)
        # A single run's carry has the interpreted layout; members integrate as one system
        # there, so their replay starts afresh.
        if self.members is None:
            interval.carry[:] = self._solver[7][0]
            interval.left = [state.states[b.index] for b in interval.part.blocks]
        else:
            interval.carry[:] = 0.0
            interval.left = None

    def _take_from_replay(self) -> None:
        """After a replayed tick that passed, the compiled loop goes on with its event memory."""
        interval = getattr(self.sim, "_interval", None)
        if interval is None or not self._solver:
            return
        EM = self._solver[4]
        members, rows, surfaces = EM.shape
        EM[:] = interval.event_memory.reshape(rows, surfaces, members).transpose(2, 0, 1)
        if self.members is None:
            self._solver[0][0] = interval.h
            self._solver[7][0] = interval.carry
        else:
            self._solver[7][:] = 0.0  # each member's solver starts afresh

    def _buffers(self, k0: int, k1: int, m: int) -> tuple[list, Any, np.ndarray, np.ndarray]:
        """Each recorder's hits in [k0, k1) and its row buffer; the row counts and stop table."""
        plan = self.sim.plan
        hits = [_hits(plan, name, k0, k1) for _r, name, _w in self.recorders]
        records = self.loop.record_buffers(m, [len(h) for h in hits])
        counts = np.zeros((m, len(self.recorders)), dtype=np.int64)
        stop = np.zeros((m, 2), dtype=np.int64)
        return hits, records, counts, stop

    def _keep(self, state, X, V, hits, records, logs, k_stop: int) -> None:
        """Store the run state and hand the rows of the ticks before ``k_stop`` to the logs."""
        if self.members is None:
            state.states = unflat(X[0].tolist(), self.trace.state_widths)
            state.values = unflat(V[0].tolist(), self.trace.value_widths)
        else:
            state.states = unflat(list(X.T.copy()), self.trace.state_widths)
            state.values = unflat(list(V.T.copy()), self.trace.value_widths)
        if logs is None:
            return
        for n, (_r, name, _width) in enumerate(self.recorders):
            if name not in logs:
                continue
            ticks = hits[n][: int(np.searchsorted(hits[n], k_stop))]
            rows = records[n][:, : len(ticks), :]
            log = logs[name]
            if hasattr(log, "add_block"):
                log.add_block(ticks, rows[0] if self.members is None else rows)
            elif self.members is None:
                log.extend((int(k), *row) for k, row in zip(ticks, rows[0].tolist(), strict=True))
            else:
                log.extend((int(k), *rows[:, i, :].T) for i, k in enumerate(ticks))


#: The solver arrays a compiled call carries on from one tick to the next, restored
#: when its members run again: step sizes, counts, event memory, carries.
_CARRIED = (0, 1, 4, 7)

#: Time events a compiled chunk's table may hold (a longer chunk is cut short).
MAX_TIME_EVENTS = 100_000


def _hits(plan: Any, name: str, k0: int, k1: int) -> np.ndarray:
    """The ticks in [k0, k1) at which block ``name`` hits."""
    slot = plan.slots[name]
    first = max(k0, slot.offset)
    first += (slot.offset - first) % slot.period
    return np.arange(first, k1, slot.period, dtype=np.int64)
