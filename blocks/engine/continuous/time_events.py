"""The switching times of the held sources that a stretch of a run needs, as one table.

A source with time events (:attr:`blocks.Block.has_time_events`: a step, a
pulse) tells its next switching time after any time. The solver needs, from any
time it may reach, the first switch after it: for a stretch of ticks, every
switch up to the stretch's last tick and the first one after it of each source.
The table is the increasing array of those times, ending with inf (the solver's
``times``: :func:`blocks.engine.continuous.carry.next_time` reads it); a part
without held sources has the empty table.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import numpy as np

from blocks.engine.block import Block
from blocks.errors import SimulationError

#: The table of a part without held sources.
NO_TIME_EVENTS = np.zeros(0)


def time_event_table(
    sources: Sequence[tuple[str, Block]],
    t_from: float,
    t_to: float,
    *,
    complete_to: float | None = None,
    limit: int | None = None,
) -> tuple[np.ndarray, float]:
    """The switches of ``sources`` ((name, block) pairs) after ``t_from`` (s) that a solver
    going on to ``t_to`` needs, and the time up to which the table is whole.

    With ``limit``, the table stops growing past ``limit`` switches, but never before
    ``complete_to``; the time returned is then the last switch it holds, else ``t_to``.
    """
    if not sources:
        return NO_TIME_EVENTS, t_to
    complete_to = t_from if complete_to is None else complete_to
    heap = [(_next(name, block, t_from), i) for i, (name, block) in enumerate(sources)]
    heapq.heapify(heap)
    times: list[float] = []
    reached = t_to
    while heap[0][0] <= t_to:
        t, i = heap[0]
        if limit is not None and len(times) >= limit and t > complete_to:
            reached = times[-1]
            break
        times.append(t)
        name, block = sources[i]
        heapq.heapreplace(heap, (_next(name, block, t), i))
    times.extend(t for t, _ in heap)  # each source's first switch after the table's end
    return np.unique(np.array([*times, math.inf])), reached


def _next(name: str, block: Block, t: float) -> float:
    """``block.next_time_event(t)``, checked to be after ``t``."""
    after = float(block.next_time_event(t))
    if not after > t:
        raise SimulationError(
            f"block {name!r}: next_time_event({t!r}) gave {after!r}, not a time after it",
            time=t,
            block=name,
        )
    return after
