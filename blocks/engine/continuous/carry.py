"""The adaptive solver's steps across ticks: what it carries from one tick to the next.

Part of the interval source (:mod:`.interval`): plain functions on arrays, run
as Python and compiled by numba.

A tick interval asks the solver for the state at the next tick. A step of
``dopri5`` or ``dop853`` ends at a tick only where something the continuous
part reads may change there (the caller says so: ``restart`` at this tick,
``t_stop`` the next such tick) or at a time event of a held source
(``times``); elsewhere the step goes on across the tick, and the state at the
tick comes from the step's dense output (4th order for dopri5, 7th for
dop853), as scipy's ``t_eval`` rows do. Between two calls the solver keeps, in
one float64 array ``carry`` (:func:`carry_size`):

* its scalars: whether it is live, its time ``C_T`` (the end of its last step,
  or a located crossing that waits), the last step's start, end and size, the
  tick it last handed a state out for, and flags: the next step starts afresh
  (f evaluated again, the step chosen again: after a restart, an event, or a
  step that landed on a stop), a crossing waits at ``C_T``, the dense output
  is ready, the last step was cut to land on its stop;
* per surface: the references at ``C_T``, the crossed flags and the bands of
  the crossing that waits (applied when the solver goes past it; a restart
  before it forgets it);
* rows of the state's length: the work array of the last step (its stages,
  dense coefficients and new state), the state at its start and the state at
  ``C_T``.

A step longer than a tick has its surfaces looked at on its dense output every
tick's length too (:func:`first_crossed_piece`), not only at its end: a surface
that goes through zero and back inside a long step (a limited integrator held at
its limit, whose step grows while its input turns) is seen as when every tick
ended a step. A crossing located after the tick asked for waits: the tick gets
the state before it, interpolated, and the event applies in the call that
passes it. A
restart (the caller's ``restart``, a carry that is not live, or a tick that is
not the one it handed out last) starts again from the state the caller gives,
as every interval did before, so a run whose every tick ends a step integrates
exactly as then.
"""

from __future__ import annotations

import math

import numpy as np

from blocks.engine.continuous.interval import M_BAND, apply_event
from blocks.engine.solver.constants import (
    N_WORK,
    NOT_FINITE,
    REACHED,
    STIFF,
    STIFF_STEPS,
    W_SCRATCH,
    W_YNEW,
)
from blocks.engine.solver.dense import dense_state
from blocks.engine.solver.embedded import accepted_step, dense_ready, first_step, step_controls
from blocks.engine.solver.events import any_crossed, settle_crossing, take_references
from blocks.engine.solver.hooks import crossings, rhs
from blocks.engine.solver.rows import all_finite, copy_rows

#: The carry's scalars.
C_LIVE = 0  # 1.0 while the carry holds the solver of a run going on
C_T = 1  # the solver's time, s
C_TA = 2  # the start of the last step, s
C_TB = 3  # its end, s
C_HS = 4  # its size, s
C_OUT = 5  # the tick it last handed a state out for, s
C_FRESH = 6  # 1.0: the next step starts afresh at C_T
C_EVENT = 7  # 1.0: a crossing located at C_T waits to be applied
C_DENSE = 8  # 1.0: the last step's dense output is ready
C_LANDED = 9  # 1.0: the last step was cut to land on its stop
C_SCALARS = 10
#: Its rows of the state's length: the work array W, then these two.
R_Y0 = N_WORK  # the state at the last step's start
R_YT = N_WORK + 1  # the state at C_T
CARRY_ROWS = N_WORK + 2


def carry_size(ny: int, nz: int) -> int:
    """Floats in the carry of ``ny`` state components and ``nz`` surfaces."""
    return C_SCALARS + 3 * nz + CARRY_ROWS * ny


def next_end_tick(k: int, table: np.ndarray, n_startup: int, n_phases: int) -> int:
    """The first tick >= k that ends a step, from :meth:`.step_ends.StepEnds.table` (-1: none)."""
    if k < n_startup:
        j = table[k]
        if j >= 0:
            return j
        k = n_startup
    d = table[n_startup + k % n_phases]
    if d < 0:
        return -1
    return k + d


def next_time(times: np.ndarray, t: float) -> float:
    """The first of the increasing ``times`` after ``t`` (s; inf: none)."""
    lo = 0
    hi = times.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if times[mid] <= t:
            lo = mid + 1
        else:
            hi = mid
    if lo < times.shape[0]:
        return times[lo]
    return np.inf


def piece_end(ta, tb, h, i, pieces) -> float:  # fmt: skip
    """The end of piece i (1..pieces) of the step (ta, tb) of size h cut in equal pieces (s)."""
    if i >= pieces:
        return tb
    return ta + h * (i / pieces)


def first_crossed_piece(method, ta, tb, h, pieces, y0, W, args, g, G, stats,
                        band) -> int:  # fmt: skip
    """The first piece of the step (ta, y0) -> (tb, W[W_YNEW]) at whose end a surface has crossed.

    The step is cut into ``pieces`` equal pieces (:func:`piece_end`; its dense output
    ready when more than one) and the surfaces evaluated at each piece's end, in order,
    against the references ``g``, which each end without a crossing renews
    (``take_references``, as at a step's end: a surface masked after an event gets its
    sign again where it leaves its band). Returns that piece's number i (1..pieces),
    with ``g`` the references and ``G[1]`` the values at its start, ``G[0]`` those at
    its end; or 0 when no surface has crossed, ``G[0]`` then the values at tb and ``g``
    the references before its last piece.
    """
    ys = W[W_SCRATCH]
    copy_rows(G[1], g)
    for i in range(1, pieces + 1):
        if i < pieces:
            dense_state(method, i / pieces, h, y0, W[W_YNEW], W, ys)
            crossings(piece_end(ta, tb, h, i, pieces), ys, args, G[0])
        else:
            crossings(tb, W[W_YNEW], args, G[0])
        stats[3] += 1
        if any_crossed(g, G[0]):
            return i
        if i < pieces:
            copy_rows(G[1], G[0])
            copy_rows(g, G[0])
            take_references(g, band)
    return 0


def integrate_carried(method, t0, t1, y, h, args, rtol, atol, max_step, stats, max_steps,
                      events, counts, memory, carry, restart, t_stop, times):  # fmt: skip
    """Advance the solver to the tick ``t1`` and write the state there into ``y``.

    ``y`` holds the run's state at the tick ``t0`` on entry; ``times`` the time events
    ahead, increasing, ending with inf (empty: the part has no held sources). Returns
    (status, t, h): REACHED with t1, or the failing status with the time and state
    (in ``y``) the solver reached. See the module docstring.
    """
    nz = (carry.shape[0] - C_SCALARS - CARRY_ROWS * y.size) // 3
    S = carry[:C_SCALARS]
    g = carry[C_SCALARS : C_SCALARS + nz]
    crossed = carry[C_SCALARS + nz : C_SCALARS + 2 * nz]
    waiting = carry[C_SCALARS + 2 * nz : C_SCALARS + 3 * nz]
    W = carry[C_SCALARS + 3 * nz :].reshape((CARRY_ROWS, *y.shape))
    Y0 = W[R_Y0]
    YT = W[R_YT]
    ynew = W[W_YNEW]
    band = memory[M_BAND]
    G = np.empty((4, nz))
    k_end = step_controls(method)[4]
    counters = np.zeros(2, dtype=np.int64)
    counters[0] = stats[4]
    counters[1] = stats[5]
    sourced = times.shape[0] > 0
    if restart != 0 or S[C_LIVE] == 0.0 or S[C_OUT] != t0:
        S[C_LIVE] = 1.0
        S[C_T] = t0
        S[C_FRESH] = 1.0
        S[C_EVENT] = 0.0
        copy_rows(YT, y)
        if sourced:
            time_sources(t0, YT, args)  # noqa: F821 - bound where the source runs
        if nz > 0:
            crossings(t0, YT, args, g)
            stats[3] += 1
            take_references(g, band)
    elif sourced:
        time_sources(S[C_T], YT, args)  # noqa: F821 - the held sources where the solver is
    budget = max_steps
    while True:
        tc = S[C_T]
        if S[C_EVENT] != 0.0 and tc <= t1:
            copy_rows(band, waiting)
            status, h = apply_event(method, tc, YT, h, args, g, crossed, band, stats, events,
                                    counts, memory)  # fmt: skip
            if status != REACHED:
                copy_rows(y, YT)
                return status, tc, h
            S[C_EVENT] = 0.0
            S[C_FRESH] = 1.0
        if tc >= t1:
            if tc == t1:
                copy_rows(y, YT)
            else:
                if S[C_DENSE] == 0.0:
                    landed = S[C_LANDED] != 0.0
                    if not dense_ready(method, landed, S[C_TB], S[C_HS], S[C_TA], Y0, W, args,
                                       stats):  # fmt: skip
                        copy_rows(y, YT)
                        return NOT_FINITE, tc, h
                    S[C_DENSE] = 1.0
                theta = (t1 - S[C_TA]) / S[C_HS]
                dense_state(method, theta, S[C_HS], Y0, ynew, W, y)
            S[C_OUT] = t1
            return REACHED, t1, h
        te = next_time(times, tc) if sourced else np.inf
        stop = min(t_stop, te)
        if S[C_FRESH] != 0.0:
            rhs(tc, YT, args, W[0])
            stats[2] += 1
            if not all_finite(W[0]):
                copy_rows(y, YT)
                return NOT_FINITE, tc, h
            h = first_step(method, tc, stop, YT, W, h, args, rtol, atol, max_step, stats)
            S[C_FRESH] = 0.0
        else:
            copy_rows(W[0], W[k_end])  # first same as last
            h = min(h, max_step)
        copy_rows(Y0, YT)
        status, tb, hs, h, landed, trials = accepted_step(
            method, tc, stop, Y0, W, h, args, rtol, atol, max_step, stats, budget, counters, True
        )
        budget -= trials
        if status != REACHED:
            copy_rows(y, YT)
            return status, tc, h
        S[C_TA] = tc
        S[C_TB] = tb
        S[C_HS] = hs
        S[C_DENSE] = 0.0
        S[C_LANDED] = 1.0 if landed else 0.0
        if tb > t1:  # ticks inside the step: its dense output now, on the inputs it had
            if not dense_ready(method, landed, tb, hs, tc, Y0, W, args, stats):
                copy_rows(y, YT)
                return NOT_FINITE, tc, h
            S[C_DENSE] = 1.0
        if nz > 0:
            # A step longer than a tick is looked at every tick's length (it then holds a
            # tick, after t1, so its dense output is ready).
            pieces = 1
            if hs > t1 - t0:
                pieces = math.ceil(hs / (t1 - t0))
            i = first_crossed_piece(method, tc, tb, hs, pieces, Y0, W, args, g, G, stats, band)
            if i > 0:
                if S[C_DENSE] == 0.0:
                    if not dense_ready(method, landed, tb, hs, tc, Y0, W, args, stats):
                        copy_rows(y, YT)
                        return NOT_FINITE, tc, h
                    S[C_DENSE] = 1.0
                t_lo = tc if i == 1 else piece_end(tc, tb, hs, i - 1, pieces)
                t_hi = piece_end(tc, tb, hs, i, pieces)
                copy_rows(waiting, band)  # the crossing's bands wait with it
                S[C_T] = settle_crossing(method, tc, tb, hs, t_lo, t_hi, Y0, W, args, g, G,
                                         crossed, stats, waiting, YT)  # fmt: skip
                S[C_EVENT] = 1.0
                continue
            copy_rows(g, G[0])
            take_references(g, band)
        copy_rows(YT, ynew)
        S[C_T] = tb
        if landed:  # on a tick that ends a step, or a time event: the next starts afresh
            S[C_FRESH] = 1.0
            if sourced and tb == te:
                time_sources(tb, YT, args)  # noqa: F821
        if counters[0] >= STIFF_STEPS:
            copy_rows(y, YT)
            return STIFF, tb, h
