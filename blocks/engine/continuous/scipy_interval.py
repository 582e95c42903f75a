"""Stiff continuous parts: the tick intervals integrated by scipy's implicit methods.

``radau`` and ``bdf`` step :class:`scipy.integrate.Radau` / :class:`~scipy.integrate.BDF`
(interpreted runs only: each stage is a Python call). One solver object steps
across the ticks, keeping its state, step size and (BDF) order, for as long as
nothing the continuous part reads changes: the rules of the engine's own
solver (:mod:`.carry`), with the same ``restart``, ``t_stop`` and time events.
A tick inside a step gets the state from the step's dense output. Events
follow the engine's rules (:mod:`blocks.engine.solver`, :mod:`.interval`):
after each step the surfaces are evaluated; where one changed sign the earliest
crossing is bracketed on the step's dense output to 1e-12 s and the state is
taken at the bracket's right end, where the surface already has its new sign;
the crossed surfaces are masked within their bands, Zeno is tested, the event
applies (when the run passes it: a crossing after the tick asked for waits) and
the implicit method starts afresh from there, as at a time event or a tick
whose inputs changed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from blocks.engine.continuous.carry import C_LIVE, C_OUT, C_SCALARS, CARRY_ROWS, next_time
from blocks.engine.continuous.interval import M_BAND, first_step_cap, log_events, note_events
from blocks.engine.continuous.options import SCIPY_METHODS, SolverOptions
from blocks.engine.solver.constants import (
    NOT_FINITE,
    REACHED,
    ROOT_TOL,
    STEP_TOO_SMALL,
    TOO_MANY_STEPS,
    ZENO,
    ZENO_GAP,
)
from blocks.engine.solver.events import set_bands, take_references


class _Carried:
    """What the scipy solver keeps from one tick to the next (the carry's flags say if live)."""

    def __init__(self) -> None:
        self.solver: Any = None  # the scipy solver object stepping on, or None (start afresh)
        self.t = 0.0  # the solver's time, s
        self.y = np.zeros(0)  # the state there
        self.dense: Any = None  # the last step's dense output (for ticks inside it)
        self.t_old = 0.0  # the last step's start, s
        self.first: float | None = None  # the first step after an event: at most this
        self.waiting: tuple | None = None  # a located crossing: (t*, y*, crossed, bands)
        self.args: Any = None  # the current call's args (the right-hand side reads them)


def scipy_interval(functions: Any, apply_events: Callable, options: SolverOptions) -> Callable:
    """A function with the signature of :func:`.interval.integrate_interval`, run by scipy."""
    import scipy.integrate

    solver_class = getattr(scipy.integrate, SCIPY_METHODS[options.method])
    kept = _Carried()

    def integrate(method, t0, t1, y, h, args, rtol, atol, max_step, stats, max_steps, events,
                  counts, memory, carry, restart, t_stop, times):  # fmt: skip
        del method, h
        band = memory[M_BAND]
        g = kept_g(carry, y.shape[0])
        kept.args = args

        def surfaces(t: float, state: np.ndarray) -> np.ndarray:
            values = np.zeros_like(g)
            functions.crossings(t, state, kept.args, values)
            stats[3] += 1
            return values

        def fun(tt: float, yy: np.ndarray) -> np.ndarray:
            out = np.zeros_like(yy)
            functions.rhs(tt, yy, kept.args, out)
            stats[2] += 1
            return out

        sourced = times.shape[0] > 0
        if restart or carry[C_LIVE] == 0.0 or carry[C_OUT] != t0:
            carry[C_LIVE] = 1.0
            kept.solver, kept.dense, kept.waiting, kept.first = None, None, None, None
            kept.t, kept.y, kept.t_old = t0, y.copy(), t0
            if sourced:
                functions.time_sources(t0, kept.y, args)
            if g.shape[0]:
                g[:] = surfaces(t0, kept.y)
                take_references(g, band)
        elif sourced:
            functions.time_sources(kept.t, kept.y, args)
        steps = 0
        while True:
            if kept.waiting is not None and kept.waiting[0] <= t1:
                status = _apply_waiting(kept, g, band, events, counts, memory, apply_events)
                if status != REACHED:
                    y[:] = kept.y
                    return status, kept.t, 0.0
                if g.shape[0]:
                    g[:] = surfaces(kept.t, kept.y)
                    take_references(g, band)
            if kept.t >= t1:
                y[:] = kept.y if kept.t == t1 else kept.dense(t1)
                carry[C_OUT] = t1
                return REACHED, t1, 0.0
            te = next_time(times, kept.t) if sourced else np.inf
            stop = min(t_stop, te)
            if kept.solver is None:
                first = kept.first
                if first is not None:
                    first = min(first, stop - kept.t)
                kept.solver = solver_class(
                    fun, kept.t, kept.y.copy(), stop, rtol=rtol, atol=atol, max_step=max_step,
                    first_step=first,
                )  # fmt: skip
                kept.first = None
            solver = kept.solver
            message = solver.step()
            steps += 1
            if message is not None or solver.status == "failed":
                y[:] = kept.y
                return STEP_TOO_SMALL, kept.t, 0.0
            if steps > max_steps:
                y[:] = kept.y
                return TOO_MANY_STEPS, kept.t, 0.0
            if not np.all(np.isfinite(solver.y)):
                y[:] = kept.y
                return NOT_FINITE, kept.t, 0.0
            stats[0] += 1
            kept.t_old, kept.dense = solver.t_old, None
            if g.shape[0]:
                piece, at_end = _first_crossed_piece(solver, t1 - t0, g, band, surfaces)
                if piece is not None:
                    kept.dense = solver.dense_output()
                    kept.solver = None  # the implicit method starts afresh after the event
                    _locate(kept, *piece, g, band, surfaces)
                    continue
                g[:] = at_end
                take_references(g, band)
            kept.t, kept.y = solver.t, solver.y.copy()
            if kept.t >= t1 or solver.status == "finished":
                kept.dense = solver.dense_output()
            if solver.status == "finished":  # on a stop: a tick that ends a step, a time event
                kept.solver = None
                if sourced and kept.t == te:
                    functions.time_sources(kept.t, kept.y, args)

    return integrate


def kept_g(carry: np.ndarray, ny: int) -> np.ndarray:
    """The surface references in the carry (:mod:`.carry`'s layout)."""
    nz = (carry.shape[0] - C_SCALARS - CARRY_ROWS * ny) // 3
    return carry[C_SCALARS : C_SCALARS + nz]


def _first_crossed_piece(solver: Any, tick: float, g, band, surfaces) -> tuple:
    """The first piece of the solver's last step in which a surface crossed, if any.

    A step longer than a tick (``tick``, s) is cut into equal pieces no longer than one,
    the surfaces looked at on its dense output at each piece's end, each end without a
    crossing renewing the references ``g`` (as the engine's own methods do,
    :func:`.carry.first_crossed_piece`). Returns ((t_lo, t_hi, the surfaces at t_lo,
    those that changed at t_hi) or None, the surfaces at the last end looked at).
    """
    ta, tb = solver.t_old, solver.t
    pieces = int(np.ceil((tb - ta) / tick)) if tb - ta > tick else 1
    dense = solver.dense_output() if pieces > 1 else None
    t_lo, g_lo = ta, g.copy()
    for i in range(1, pieces + 1):
        t = tb if i == pieces else ta + (tb - ta) * (i / pieces)
        values = surfaces(t, solver.y if i == pieces else dense(t))
        changed = _changed(g, values)
        if np.any(changed):
            return (t_lo, t, g_lo, changed), values
        if i < pieces:
            t_lo, g_lo = t, values
            g[:] = values
            take_references(g, band)
    return None, values


def _locate(kept: _Carried, ta: float, tb: float, g_ta, changed, g, band, surfaces) -> None:
    """The earliest crossing in (ta, tb] of the last step, bracketed; it waits in ``kept``.

    ``g`` are the references at the step's start, ``g_ta`` the surfaces at ``ta``.
    """
    dense = kept.dense
    t_star, g_star, g_lo, width = _earliest(dense, ta, tb, g, g_ta, changed, surfaces)
    crossed = np.where(changed & _changed(g, g_star), np.sign(g_star - g), 0.0)
    bands = band.copy()
    set_bands(crossed, g_lo, g_star, width, ROOT_TOL * max(1.0, abs(t_star)), bands)
    kept.waiting = (t_star, dense(t_star), crossed, bands)
    kept.t, kept.y = t_star, dense(t_star)


def _apply_waiting(kept: _Carried, g, band, events, counts, memory, apply_events) -> int:
    """Apply the crossing that waits in ``kept``: log, Zeno, the blocks' on_crossing."""
    t_star, _y_star, crossed, bands = kept.waiting
    kept.waiting = None
    band[:] = bands
    log_events(t_star, crossed, events, counts)
    if note_events(t_star, crossed, memory, ZENO_GAP * max(1.0, abs(t_star))):
        return ZENO
    apply_events(t_star, kept.y, kept.args, crossed)
    cap = first_step_cap(crossed, memory)
    kept.first = cap if cap < np.inf else None
    kept.solver = None
    return REACHED


def _changed(g_old: np.ndarray, g_new: np.ndarray) -> np.ndarray:
    """Where a surface has left the sign it had (the rule of blocks.engine.solver's events)."""
    return ((g_old < 0) & (g_new >= 0)) | ((g_old > 0) & (g_new <= 0))


def _earliest(dense, ta, tb, g_old, g_ta, changed, surfaces) -> tuple:
    """The earliest time in (ta, tb] where a changed surface has its new sign, bracketed.

    ``g_old`` are the references, ``g_ta`` the surfaces at ``ta``. Returns the bracket's
    right end, the surfaces there and at its left end, and its width (s).
    """
    lo, hi = ta, tb
    g_hi = surfaces(hi, dense(hi))
    g_lo = g_ta.copy()
    while hi - lo > ROOT_TOL * max(1.0, abs(hi)):
        mid = 0.5 * (lo + hi)
        g_mid = surfaces(mid, dense(mid))
        if np.any(changed & _changed(g_old, g_mid)):
            hi, g_hi = mid, g_mid
        else:
            lo, g_lo = mid, g_mid
    return hi, g_hi, g_lo, hi - lo
