"""Stiff continuous parts: one tick interval integrated by scipy's implicit methods.

``radau`` and ``bdf`` step :class:`scipy.integrate.Radau` / :class:`~scipy.integrate.BDF`
(interpreted runs only: each stage is a Python call). Events follow the engine's
rules (:mod:`blocks.engine.solver`, :mod:`.interval`): after each step the
surfaces are evaluated; where one changed sign the earliest crossing is
bracketed on the step's dense output to 1e-12 s and the state is taken at the
bracket's right end, where the surface already has its new sign; the crossed
surfaces are masked within their bands, Zeno is tested, the event applies and
the implicit method starts afresh from there (it does after every event).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from blocks.engine.continuous.interval import M_BAND, first_step_cap, log_events, note_events
from blocks.engine.continuous.options import SCIPY_METHODS, SolverOptions
from blocks.engine.solver.constants import ROOT_TOL, ZENO, ZENO_GAP
from blocks.engine.solver.events import set_bands, take_references


def scipy_interval(functions: Any, apply_events: Callable, options: SolverOptions) -> Callable:
    """A function with the signature of :func:`.interval.integrate_interval`, run by scipy."""
    import scipy.integrate

    solver_class = getattr(scipy.integrate, SCIPY_METHODS[options.method])

    def integrate(method, t0, t1, y, h, args, rtol, atol, max_step, g, crossed, stats,
                  max_steps, events, counts, memory):  # fmt: skip
        del method, h
        band = memory[M_BAND]

        def surfaces(t: float, y: np.ndarray, args: tuple, stats: np.ndarray) -> np.ndarray:
            values = np.zeros_like(g)
            functions.crossings(t, y, args, values)
            stats[3] += 1
            return values

        if g.shape[0]:
            g[:] = surfaces(t0, y, args, stats)
            take_references(g, band)
        t = t0
        steps = 0

        def fun(tt: float, yy: np.ndarray) -> np.ndarray:
            out = np.zeros_like(yy)
            functions.rhs(tt, yy, args, out)
            stats[2] += 1
            return out

        first = None  # the first step after an event: at most first_step_cap's
        while t < t1:
            solver = solver_class(
                fun, t, y.copy(), t1, rtol=rtol, atol=atol, max_step=max_step, first_step=first
            )
            while solver.status == "running":
                message = solver.step()
                steps += 1
                if message is not None or solver.status == "failed":
                    return -1, solver.t, 0.0
                if steps > max_steps:
                    return -4, solver.t, 0.0
                if not np.all(np.isfinite(solver.y)):
                    return -3, solver.t, 0.0
                stats[0] += 1
                ta, tb = solver.t_old, solver.t
                if not g.shape[0]:
                    continue
                g_new = surfaces(tb, solver.y, args, stats)
                changed = _changed(g, g_new)
                if not np.any(changed):
                    g[:] = g_new
                    take_references(g, band)
                    continue
                dense = solver.dense_output()
                t_star, g_star, g_lo, width = _earliest(
                    dense, ta, tb, g, changed, args, surfaces, stats
                )
                y[:] = dense(t_star)
                crossed[:] = np.where(changed & _changed(g, g_star), np.sign(g_star - g), 0.0)
                set_bands(crossed, g_lo, g_star, width, ROOT_TOL * max(1.0, abs(t_star)), band)
                log_events(t_star, crossed, events, counts)
                if note_events(t_star, crossed, memory, ZENO_GAP * max(1.0, abs(t_star))):
                    return ZENO, t_star, 0.0
                apply_events(t_star, y, args, crossed)
                cap = first_step_cap(crossed, memory)
                first = min(cap, t1 - t_star) if cap < np.inf and t_star < t1 else None
                g[:] = surfaces(t_star, y, args, stats)
                take_references(g, band)
                t = t_star
                break
            else:
                y[:] = solver.y
                t = t1
        return 0, t1, 0.0

    return integrate


def _changed(g_old: np.ndarray, g_new: np.ndarray) -> np.ndarray:
    """Where a surface has left the sign it had (the rule of blocks.engine.solver's events)."""
    return ((g_old < 0) & (g_new >= 0)) | ((g_old > 0) & (g_new <= 0))


def _earliest(dense, ta, tb, g_old, changed, args, surfaces, stats) -> tuple:
    """The earliest time in (ta, tb] where a changed surface has its new sign, bracketed.

    Returns the bracket's right end, the surfaces there and at its left end, and its width (s).
    """
    lo, hi = ta, tb
    g_hi = surfaces(hi, dense(hi), args, stats)
    g_lo = g_old.copy()
    while hi - lo > ROOT_TOL * max(1.0, abs(hi)):
        mid = 0.5 * (lo + hi)
        g_mid = surfaces(mid, dense(mid), args, stats)
        if np.any(changed & _changed(g_old, g_mid)):
            hi, g_hi = mid, g_mid
        else:
            lo, g_lo = mid, g_mid
    return hi, g_hi, g_lo, hi - lo
