"""The continuous part of an interpreted (or generated-Python) run, integrated tick by tick.

Between tick k and k + 1 the solver integrates the run's continuous states with
the blocks' own functions (:mod:`.interpreted`), stops at every located event,
applies the blocks' ``on_crossing`` there and goes on. The run state is changed
in place, as a tick changes it.

The solver's steps end at a tick only where the part's inputs or state may
change (:mod:`.carry`): where the plan's schedule says so (:mod:`.step_ends`),
or where the tick's updates changed a continuous block's state (a reset), which
this class sees by comparing the states with those it left.
"""

from __future__ import annotations

import math

import numpy as np

from blocks.engine.continuous.carry import carry_size, next_end_tick
from blocks.engine.continuous.interpreted import InterpretedFunctions
from blocks.engine.continuous.interval import bind_interval, fresh_memory
from blocks.engine.continuous.options import SolverOptions
from blocks.engine.continuous.part import ContinuousPart
from blocks.engine.continuous.solver_faults import solver_failure
from blocks.engine.continuous.time_events import NO_TIME_EVENTS, time_event_table
from blocks.engine.faults import block_failure
from blocks.engine.flat_state import flat
from blocks.engine.schedule import ExecutionPlan
from blocks.engine.solver import METHODS
from blocks.errors import SimulationError

_NO_MEMBER = np.zeros(0)

#: Events a run keeps (time, surface, direction); all are counted.
MAX_EVENTS_KEPT = 100_000


class IntervalSolver:
    """Advances the continuous states of a run from one tick to the next."""

    def __init__(
        self,
        plan: ExecutionPlan,
        part: ContinuousPart,
        options: SolverOptions,
        members: int | None,
    ) -> None:
        self.plan = plan
        self.part = part
        self.options = options
        self.functions = InterpretedFunctions(plan, part, members)
        m = members or 1
        if options.in_engine:
            self._integrate = bind_interval(
                self.functions.rhs,
                self.functions.crossings,
                self._apply_events,
                self.functions.time_sources,
            )
        else:
            from blocks.engine.continuous.scipy_interval import scipy_interval

            self._integrate = scipy_interval(self.functions, self._apply_events, options)
        self._generated = None  # the python engine's generated right-hand side (use_generated)
        self.stats = np.zeros(6, dtype=np.int64)  # steps, rejected, f, g; stiffness counters
        self.events = np.zeros((MAX_EVENTS_KEPT, 3))
        self.event_count = np.zeros(1, dtype=np.int64)
        #: Per surface: its band, its last event's time, its short gaps in a row
        #: (:mod:`.interval`), carried from one tick interval to the next.
        self.event_memory = fresh_memory(part.surfaces * m)
        #: What the solver keeps from one tick to the next (:mod:`.carry`).
        self.carry = np.zeros(carry_size(part.size * m, part.surfaces * m))
        self.h = 0.0
        self._ends = part.ends.table()
        self._n_startup, self._n_phases = len(part.ends.startup), len(part.ends.phases)
        blocks = plan.diagram.blocks
        self._sources = [(slot.name, blocks[slot.name]) for slot in part.sources]
        #: The continuous blocks' states as the last interval left them (None: a run starts).
        self.left: list[tuple] | None = None

    def use_generated(self, programs) -> None:
        """Integrate with the traced part generated as Python (the python engine), not block calls.

        An interval that fails on it is integrated again with the blocks' own functions,
        which name the fault (the continuous part traced, so all of it can be rewound).
        """
        from blocks.engine.trace.python_continuous import build_python_continuous

        if self.options.in_engine and self.functions.members is None:
            self._generated = build_python_continuous(programs)
            self._y_index = np.array(self.part.y_index, dtype=np.intp)

    def reset(self) -> None:
        """Forget the step size, the statistics and the events (a new run starts)."""
        self.h = 0.0
        self.stats[:] = 0
        self.event_count[:] = 0
        self.event_memory[:] = fresh_memory(self.event_memory.shape[1])
        self.carry[:] = 0.0
        self.left = None

    def _apply_events(self, t: float, y: np.ndarray, args: tuple, crossed: np.ndarray) -> None:
        states = self.functions.on_crossing(t, y, args, crossed)
        args[0][:] = states
        y[:] = self.functions.gather(states)

    def advance(self, k: int, states: list, values: list, dt: float) -> None:
        """Integrate from tick ``k`` to tick ``k + 1`` (``states`` changed in place)."""
        t0, t1 = k * dt, (k + 1) * dt
        restart = self._changed(k, states)
        following = next_end_tick(k + 1, self._ends, self._n_startup, self._n_phases)
        t_stop = following * dt if following >= 0 else math.inf
        times = time_event_table(self._sources, t0, t1)[0] if self._sources else NO_TIME_EVENTS
        crossing = (restart, t_stop, times)
        if self._generated is None or not self._advance_generated(k, states, values, dt, crossing):
            self._advance_blocks(k, states, values, dt, crossing)
        self.left = [states[b.index] for b in self.part.blocks]

    def _changed(self, k: int, states: list) -> bool:
        """Whether the continuous part must start afresh at tick ``k``: a run starts, a block
        whose held outputs it reads hits there, or the tick changed a continuous block's state."""
        if self.left is None:
            return True
        if next_end_tick(k, self._ends, self._n_startup, self._n_phases) == k:
            return True
        now = [states[b.index] for b in self.part.blocks]
        if self.functions.members is None:
            return now != self.left
        return not all(
            len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
            for a, b in zip(now, self.left, strict=True)
        )

    def _advance_blocks(self, k: int, states: list, values: list, dt: float, crossing) -> None:
        """The interval on the blocks' own functions."""
        o = self.options
        t0, t1 = k * dt, (k + 1) * dt
        y = self.functions.gather(states)
        args = (states, list(values) if self._sources else values)
        h = (o.step or dt) if o.method == "rk4" else self.h
        try:
            status, t, h = self._integrate(
                METHODS.get(o.method, -1), t0, t1, y, h, args, o.rtol, o.atol, o.max_step,
                self.stats, o.max_steps, self.events, self.event_count, self.event_memory,
                self.carry, *crossing,
            )  # fmt: skip
        except SimulationError:
            raise
        except Exception as exc:  # a block's own code failed between ticks: name it
            index, stage = self.functions.current
            name = list(self.plan.diagram.blocks)[index] if index >= 0 else "?"
            raise block_failure(t0, k, stage, name, exc) from exc
        self.functions.scatter(y, states)
        if o.method != "rk4":
            self.h = h
        if status != 0:
            raise solver_failure(self, status, t, y, args)

    def _advance_generated(self, k: int, states: list, values: list, dt: float, crossing) -> bool:
        """The interval on the generated functions; False (nothing changed) where it failed."""
        o, part, gen = self.options, self.part, self._generated
        try:
            X = np.array(flat(states), dtype=float)
            V = np.array(flat(values), dtype=float)
        except (TypeError, ValueError):  # a state that is not numbers (an opaque block's)
            return False
        y = X[self._y_index]
        saved = (
            self.stats.copy(),
            int(self.event_count[0]),
            self.event_memory.copy(),
            self.carry.copy(),
        )
        h = (o.step or dt) if o.method == "rk4" else self.h
        fault = np.zeros(1)
        args = (X, V, gen.shared, _NO_MEMBER, fault)
        try:
            status, _t, h = gen.integrate_interval(
                METHODS[o.method], k * dt, (k + 1) * dt, y, h, args,
                o.rtol, o.atol, o.max_step, self.stats, o.max_steps,
                self.events, self.event_count, self.event_memory, self.carry, *crossing,
            )  # fmt: skip
        except Exception:  # integrated again below, where the failing block is named
            status = -100
        if status != 0 or fault[0]:  # again with the blocks' own functions: they name it
            self.stats[:], self.event_count[0], self.event_memory[:], self.carry[:] = saved
            return False
        if o.method != "rk4":
            self.h = h
        X[self._y_index] = y
        for b in part.blocks:
            n = len(states[b.index])
            states[b.index] = tuple(X[b.state_offset : b.state_offset + n].tolist())
        return True

    def metadata(self) -> dict:
        """The solver's options, work and events, for metadata.json."""
        m = self.functions.members or 1
        kept = self.events[: int(min(self.event_count[0], MAX_EVENTS_KEPT))]
        events = [(float(t), int(i) // m, float(d), None) for t, i, d in kept]
        count = int(self.event_count[0])
        return solver_metadata(self.options, self.part, self.stats, count, events)


def solver_metadata(
    options: SolverOptions,
    part: ContinuousPart,
    stats: np.ndarray,
    event_count: int,
    events: list[tuple[float, int, float, int | None]],
) -> dict:
    """What metadata.json says of a run's solver: its options, counts and events.

    ``stats`` are the accepted and rejected steps and the rhs and surface evaluations;
    ``events`` rows are (t, surface index, direction, member or None), at most
    :data:`MAX_EVENTS_KEPT` of them kept; ``event_count`` counts them all.
    """
    shown = []
    for t, i, d, member in events[:MAX_EVENTS_KEPT]:
        event = {"t": t, "surface": part.surface_name(i), "direction": int(d)}
        if member is not None:
            event["member"] = member
        shown.append(event)
    return {
        **options.metadata(),
        "steps": int(stats[0]),
        "rejected_steps": int(stats[1]),
        "rhs_evaluations": int(stats[2]),
        "crossing_evaluations": int(stats[3]),
        "event_count": event_count,
        "events": shown,
    }
