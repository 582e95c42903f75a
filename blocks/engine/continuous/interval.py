"""One tick interval of the continuous part: integrate, stop at each event, apply it, go on.

Written in the solver's one-source style (:mod:`blocks.engine.solver`): plain
functions on arrays that run as Python and, included in a generated module,
compiled by numba. Besides the solver's ``rhs`` and ``crossings`` they call the
global ``apply_events(t, y, args, crossed)``, which applies the blocks'
``on_crossing`` in place: the new continuous state into ``y``, the new discrete
components (modes) into the run state in ``args``.

``events`` (rows of t, surface, direction) keeps the first ``len(events)`` events
of a run; ``counts[0]`` counts them all.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from blocks.engine.solver import solver_source


def integrate_interval(method, t0, t1, y, h, args, rtol, atol, max_step, g, crossed,
                       stats, max_steps, events, counts):  # fmt: skip
    """Integrate ``y`` in place over [t0, t1]; returns (status, t reached, next step)."""
    if g.shape[0] > 0:
        crossings(t0, y, args, g)  # noqa: F821 - bound where the source runs
        stats[3] += 1
    t = t0
    while True:
        status, t, h = advance(  # noqa: F821
            method, t, t1, y, h, args, rtol, atol, max_step, g, crossed, stats, max_steps
        )
        if status != 1:
            return status, t, h
        for i in range(g.shape[0]):
            if crossed[i] != 0.0:
                n = counts[0]
                if n < events.shape[0]:
                    events[n, 0] = t
                    events[n, 1] = i
                    events[n, 2] = crossed[i]
                counts[0] = n + 1
        apply_events(t, y, args, crossed)  # noqa: F821
        crossings(t, y, args, g)  # noqa: F821
        stats[3] += 1
        if t >= t1:
            return 0, t, h


def interval_source(decorator: str = "") -> str:
    """The solver's source and :func:`integrate_interval`, each function under ``decorator``."""
    own = inspect.getsource(integrate_interval)
    if decorator:
        own = decorator + "\n" + own
    return solver_source(decorator) + "\n\n" + own


def bind_interval(rhs, crossings, apply_events) -> object:
    """:func:`integrate_interval` running as Python with these three functions."""
    namespace = {"np": np, "math": math, "rhs": rhs, "crossings": crossings}
    namespace["apply_events"] = apply_events
    # Our own source text, never a diagram's: the one copy of the solver, run as Python.
    exec(compile(interval_source(""), "<blocks solver>", "exec"), namespace)
    return namespace["integrate_interval"]
