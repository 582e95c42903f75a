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
from blocks.engine.solver.binding import sum_in_order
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


def apply_event(method, t, y, h, args, g, crossed, band, stats, events, counts,
                memory):  # fmt: skip
    """The event located at ``t``, in the module docstring's order; returns (status, h).

    ZENO (nothing applied) when a surface that crossed is chattering, else REACHED with
    ``y`` and the modes in ``args`` the blocks' new state, ``g`` the references there
    and ``h`` the step to take next (0 or -cap: chosen afresh, after a jump of ``y``).
    """
    log_events(t, crossed, events, counts)
    short = ZENO_GAP * max(1.0, abs(t))
    if method == RK4:
        short = max(short, h)
    if note_events(t, crossed, memory, short):
        return ZENO, h
    before = np.empty_like(y)  # (allocated at events only: they are rare)
    copy_rows(before, y)
    apply_events(t, y, args, crossed)  # noqa: F821 - bound where the source runs
    if method != RK4 and not rows_equal(before, y):
        cap = first_step_cap(crossed, memory)
        h = -cap if cap < np.inf else 0.0  # chosen afresh, no longer than cap
    crossings(t, y, args, g)  # noqa: F821
    stats[3] += 1
    take_references(g, band)
    return REACHED, h


def fixed_steps_interval(method, t0, t1, y, h, args, max_step, stats, max_steps, events,
                         counts, memory, carry, times):  # fmt: skip
    """rk4 over [t0, t1]: every tick and every time event ends a step (equal steps between)."""
    nz = (carry.shape[0] - C_SCALARS - CARRY_ROWS * y.size) // 3  # noqa: F821
    g = carry[C_SCALARS : C_SCALARS + nz]  # noqa: F821
    crossed = carry[C_SCALARS + nz : C_SCALARS + 2 * nz]  # noqa: F821
    band = memory[M_BAND]
    sourced = times.shape[0] > 0
    if sourced:
        time_sources(t0, y, args)  # noqa: F821
    if nz > 0:
        crossings(t0, y, args, g)  # noqa: F821
        stats[3] += 1
        take_references(g, band)
    budget = max_steps  # of the whole interval, events or not
    t = t0
    while True:
        stop = min(t1, next_time(times, t)) if sourced else t1  # noqa: F821
        taken = stats[0] + stats[1]
        status, t, h = advance(  # noqa: F821
            method, t, stop, y, h, args, 0.0, 0.0, max_step, g, crossed, stats, budget, band
        )
        budget -= stats[0] + stats[1] - taken
        if status == CROSSED:
            status, h = apply_event(method, t, y, h, args, g, crossed, band, stats, events,
                                    counts, memory)  # fmt: skip
            if status != REACHED:
                return status, t, h
        elif status != REACHED:
            return status, t, h
        elif t < t1:  # a time event: the held sources switch
            time_sources(t, y, args)  # noqa: F821
        if t >= t1:
            return REACHED, t, h


def integrate_interval(method, t0, t1, y, h, args, rtol, atol, max_step, stats, max_steps,
                       events, counts, memory, carry, restart, t_stop, times):  # fmt: skip
    """Advance the continuous states from the tick ``t0`` to ``t1``; returns (status, t, h).

    ``y``: the run's continuous state at t0 on entry, at t1 (or where the solver
    stopped) on return. ``carry``: what the solver keeps between calls
    (:mod:`.carry`). ``restart``: whether the run's inputs or state changed at t0
    (the step starts there afresh); ``t_stop`` (s): the next tick at which a step must
    end (inf: none); ``times``: the held sources' time events ahead, increasing, ending
    with inf (empty: none). rk4 ends a step at every tick.
    """
    if method == RK4:
        return fixed_steps_interval(method, t0, t1, y, h, args, max_step, stats, max_steps,
                                    events, counts, memory, carry, times)  # fmt: skip
    return integrate_carried(  # noqa: F821
        method, t0, t1, y, h, args, rtol, atol, max_step, stats, max_steps, events, counts,
        memory, carry, restart, t_stop, times,
    )  # fmt: skip


def interval_functions() -> tuple:
    """The functions of the interval source, in order (this module's and :mod:`.carry`'s)."""
    from blocks.engine.continuous import carry

    return (
        log_events,
        note_events,
        first_step_cap,
        apply_event,
        carry.carry_size,
        carry.next_end_tick,
        carry.next_time,
        carry.piece_end,
        carry.first_crossed_piece,
        carry.integrate_carried,
        fixed_steps_interval,
        integrate_interval,
    )


def _interval_constants() -> str:
    """The memory rows and the carry layout, as literal assignments."""
    from blocks.engine.continuous import carry

    rows = ("M_BAND", "M_LAST", "M_GAP", "M_SHRINKS", "M_SHORTS", "M_NEXT", "M_ROWS")
    lines = [f"{name} = {globals()[name]}" for name in rows]
    lines += [f"{name} = {getattr(carry, name)}" for name in CARRY_CONSTANTS]
    return "\n".join(lines) + "\n"


#: The carry's constants that the interval source uses (:mod:`.carry`).
CARRY_CONSTANTS = (
    "C_LIVE", "C_T", "C_TA", "C_TB", "C_HS", "C_OUT", "C_FRESH", "C_EVENT", "C_DENSE",
    "C_LANDED", "C_SCALARS", "R_Y0", "R_YT", "CARRY_ROWS",
)  # fmt: skip


def interval_source(decorator: str = "") -> str:
    """The solver's source and the interval functions, each function under ``decorator``."""
    own = []
    for function in interval_functions():
        text = inspect.getsource(function)
        own.append(decorator + "\n" + text if decorator else text)
    return solver_source(decorator) + "\n\n" + _interval_constants() + "\n\n" + "\n\n".join(own)


def _no_sources(t: float, y: np.ndarray, args: object) -> None:
    """The held sources of a part that has none."""


def bind_interval(rhs, crossings, apply_events, time_sources=_no_sources) -> object:
    """:func:`integrate_interval` running as Python with these functions, on y as one row.

    The source sees the state as one (1, n) row, so that each of its row expressions is
    one numpy operation over every component (and member), its sums added in order
    (``sum_in_order``, as the compiled source adds them); the four functions get the
    state flat, as they take it.
    """

    def row_rhs(t, y, args, out):
        rhs(t, y.reshape(-1), args, out.reshape(-1))

    def row_crossings(t, y, args, out):
        crossings(t, y.reshape(-1), args, out)

    def row_events(t, y, args, crossed):
        apply_events(t, y.reshape(-1), args, crossed)

    def row_sources(t, y, args):
        time_sources(t, y.reshape(-1), args)

    namespace = {"np": np, "math": math, "rhs": row_rhs, "crossings": row_crossings}
    namespace["apply_events"] = row_events
    namespace["time_sources"] = row_sources
    # Our own source text, never a diagram's: the one copy of the solver, run as Python.
    exec(compile(interval_source(""), "<blocks solver>", "exec"), namespace)
    namespace["row_sum"] = sum_in_order
    integrate = namespace["integrate_interval"]

    def integrate_rows(method, t0, t1, y, *arguments):
        if not y.flags.c_contiguous:
            raise ValueError("y must be C-contiguous (it is updated in place)")
        return integrate(method, t0, t1, y.reshape(1, y.size), *arguments)

    return integrate_rows
