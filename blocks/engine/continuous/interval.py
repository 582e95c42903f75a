"""One tick interval of the continuous part: integrate, stop at each event, apply it, go on.

Written in the solver's one-source style (:mod:`blocks.engine.solver`): plain
functions on arrays that run as Python and, included in a generated module,
compiled by numba. Besides the solver's ``rhs`` and ``crossings`` they call the
global ``apply_events(t, y, args, crossed)``, which applies the blocks'
``on_crossing`` in place: the new continuous state into ``y``, the new discrete
components (modes) into the run state in ``args``.

``max_steps`` bounds the steps (accepted and rejected) of the whole interval,
however many events cut it.

At each event, in this order:

1. the event is logged: ``events`` (rows of t, surface, direction) keeps the
   first ``len(events)`` events of a run; ``counts[0]`` counts them all;
2. Zeno is tested (:func:`note_events`). A gap between two events of one
   surface is *short* below ZENO_GAP·max(1, |t|) s (1e-9 s near t = 1 s, a
   thousand times the location tolerance; with rk4, or below its step: a fixed
   step cannot see a flight shorter than itself). A surface is chattering when
   its gaps shrank at its last two events and the next one, extrapolated
   geometrically (d_n² / d_(n-1)), would be short, so that its events converge
   to a time the run cannot pass (a bouncing ball's bounces at its Zeno time),
   or when ZENO_EVENTS (10) short gaps came in a row (chattering at a steady
   period). The interval then stops with status ZENO (-5), before the event is
   applied;
3. the blocks' ``on_crossing`` applies;
4. if it changed a continuous state component (a reset: a bounce), the next
   step is chosen afresh, as at the start of a run (``h`` = 0; not with rk4,
   whose step is fixed): the step the controller proposed belongs to the
   trajectory before the jump, and a step longer than the next flight of a
   bouncing ball would step over its next bounce (CVODE is re-initialised after
   such an event, as FMI prescribes when ``valuesOfContinuousStatesChanged``).
   Where a surface that crossed has an extrapolated next gap (above), that first
   step is at most half of it, so that it cannot step over the event expected
   next. An event that changes modes only (the arm's wall contact) keeps the step;
5. the surfaces are evaluated on the new state and become the references, a
   surface that crossed staying masked while it is within its band
   (:mod:`blocks.engine.solver.events`), so that it cannot fire again at once.

``memory`` (6 rows of one entry per surface) carries what the rules need from
one interval to the next: the bands, the time of each surface's last event, the
gap before it, the shrinking and the short gaps before it in a row, and the
next gap extrapolated from the last two. A run starts it with
:func:`fresh_memory`.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from blocks.engine.solver import solver_source
from blocks.engine.solver.constants import (
    CROSSED,
    REACHED,
    RK4,
    ZENO,
    ZENO_EVENTS,
    ZENO_GAP,
    ZENO_SHRINKS,
)
from blocks.engine.solver.events import take_references
from blocks.engine.solver.rows import copy_rows, rows_equal

#: The rows of ``memory``: band, time of the last event, the gap before it (s),
#: shrinking gaps and short gaps in a row up to it, and the next gap extrapolated
#: from the last two (s; inf unless the gaps shrank twice in a row).
M_BAND = 0
M_LAST = 1
M_GAP = 2
M_SHRINKS = 3
M_SHORTS = 4
M_NEXT = 5
M_ROWS = 6


def fresh_memory(surfaces: int) -> np.ndarray:
    """The event memory of a run's start: no band, no event yet."""
    memory = np.zeros((M_ROWS, surfaces))
    memory[M_LAST] = -np.inf
    memory[M_GAP] = np.inf
    memory[M_NEXT] = np.inf
    return memory


def log_events(t: float, crossed: np.ndarray, events: np.ndarray, counts: np.ndarray) -> None:
    """Append the event at ``t`` (one row per crossed surface) to ``events``; count them all."""
    for i in range(crossed.shape[0]):
        if crossed[i] != 0.0:
            n = counts[0]
            if n < events.shape[0]:
                events[n, 0] = t
                events[n, 1] = i
                events[n, 2] = crossed[i]
            counts[0] = n + 1


def note_events(t: float, crossed: np.ndarray, memory: np.ndarray, short: float) -> bool:
    """Record the event at ``t`` in ``memory``; whether a surface that crossed is chattering.

    ``short`` (s): a gap below it is short. See the module docstring for the rule.
    """
    zeno = False
    for i in range(crossed.shape[0]):
        if crossed[i] != 0.0:
            gap = t - memory[M_LAST, i]
            before = memory[M_GAP, i]
            if gap < before and before < np.inf:
                memory[M_SHRINKS, i] += 1.0
            else:
                memory[M_SHRINKS, i] = 0.0
            if gap < short:
                memory[M_SHORTS, i] += 1.0
            else:
                memory[M_SHORTS, i] = 0.0
            memory[M_LAST, i] = t
            memory[M_GAP, i] = gap
            memory[M_NEXT, i] = np.inf
            if memory[M_SHRINKS, i] >= ZENO_SHRINKS:
                memory[M_NEXT, i] = gap * (gap / before)  # a geometric series' next term
            if memory[M_NEXT, i] < short or memory[M_SHORTS, i] >= ZENO_EVENTS:
                zeno = True
    return zeno


def first_step_cap(crossed: np.ndarray, memory: np.ndarray) -> float:
    """Half the shortest next gap extrapolated for the surfaces that crossed (s; inf: none)."""
    cap = np.inf
    for i in range(crossed.shape[0]):
        if crossed[i] != 0.0:
            cap = min(cap, 0.5 * memory[M_NEXT, i])
    return cap


def integrate_interval(method, t0, t1, y, h, args, rtol, atol, max_step, g, crossed,
                       stats, max_steps, events, counts, memory):  # fmt: skip
    """Integrate ``y`` in place over [t0, t1]; returns (status, t reached, next step)."""
    band = memory[M_BAND]
    if g.shape[0] > 0:
        crossings(t0, y, args, g)  # noqa: F821 - bound where the source runs
        stats[3] += 1
        take_references(g, band)
    budget = max_steps  # of the whole interval, events or not
    t = t0
    while True:
        taken = stats[0] + stats[1]
        status, t, h = advance(  # noqa: F821
            method, t, t1, y, h, args, rtol, atol, max_step, g, crossed, stats, budget, band
        )
        budget -= stats[0] + stats[1] - taken
        if status != CROSSED:
            return status, t, h
        log_events(t, crossed, events, counts)
        short = ZENO_GAP * max(1.0, abs(t))
        if method == RK4:
            short = max(short, h)
        if note_events(t, crossed, memory, short):
            return ZENO, t, h
        before = np.empty(y.shape[0])  # (allocated at events only: they are rare)
        copy_rows(before, y)
        apply_events(t, y, args, crossed)  # noqa: F821
        if method != RK4 and not rows_equal(before, y):
            cap = first_step_cap(crossed, memory)
            h = -cap if cap < np.inf else 0.0  # chosen afresh, no longer than cap
        crossings(t, y, args, g)  # noqa: F821
        stats[3] += 1
        take_references(g, band)
        if t >= t1:
            return REACHED, t, h


#: The functions of this module in the interval source, in order.
INTERVAL_FUNCTIONS = (log_events, note_events, first_step_cap, integrate_interval)


def interval_source(decorator: str = "") -> str:
    """The solver's source and this module's functions, each function under ``decorator``."""
    own = []
    for function in INTERVAL_FUNCTIONS:
        text = inspect.getsource(function)
        own.append(decorator + "\n" + text if decorator else text)
    rows = ("M_BAND", "M_LAST", "M_GAP", "M_SHRINKS", "M_SHORTS", "M_NEXT")
    constants = "".join(f"{name} = {globals()[name]}\n" for name in rows)
    return solver_source(decorator) + "\n\n" + constants + "\n\n" + "\n\n".join(own)


def bind_interval(rhs, crossings, apply_events) -> object:
    """:func:`integrate_interval` running as Python with these three functions."""
    namespace = {"np": np, "math": math, "rhs": rhs, "crossings": crossings}
    namespace["apply_events"] = apply_events
    # Our own source text, never a diagram's: the one copy of the solver, run as Python.
    exec(compile(interval_source(""), "<blocks solver>", "exec"), namespace)
    return namespace["integrate_interval"]
