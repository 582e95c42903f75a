"""Where a run's time goes: each block's kernels timed with ``perf_counter``.

:func:`attach_profiler` replaces the output and update functions in a
simulator's compiled plan with timed wrappers (the blocks themselves are not
touched), so the next run measures every call. It profiles the interpreted run loop
(the fused fast path of single-rate diagrams inlines the blocks and has no
calls to time; its shares are close, its total smaller). The wrapper's own cost is
measured once and subtracted; a profiled run is still slower than a plain one,
so read the shares, not the total.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from blocks.engine.simulator import Simulator


@dataclass
class BlockTiming:
    """Time spent in one block's kernels (s) and the number of calls."""

    name: str
    output_time: float = 0.0
    output_calls: int = 0
    update_time: float = 0.0
    update_calls: int = 0

    @property
    def calls(self) -> int:
        return self.output_calls + self.update_calls

    @property
    def time(self) -> float:
        return self.output_time + self.update_time


class Profiler:
    """The timings of the blocks of one simulator, gathered while it runs."""

    def __init__(self, simulator: Simulator) -> None:
        self.simulator = simulator
        names = list(simulator.diagram.blocks)
        self.timings = [BlockTiming(n) for n in names]
        self.overhead = _wrapper_overhead()
        self.wall_time = 0.0

    def report(self, wall_time: float) -> list[tuple[str, float, float, int]]:
        """Rows ``(block, share of the run, µs per call, calls)``, the costliest first."""
        self.wall_time = wall_time
        rows = []
        for timing in self.timings:
            if timing.calls == 0:
                continue
            net = max(0.0, timing.time - self.overhead * timing.calls)
            rows.append(
                (
                    timing.name,
                    net / wall_time if wall_time else 0.0,
                    1e6 * net / timing.calls,
                    timing.calls,
                )
            )
        rows.sort(key=lambda r: -r[1])
        return rows

    def table(self, wall_time: float) -> str:
        """The report as a text table, with the scheduler's share in the last row."""
        rows = self.report(wall_time)
        rest_label = "(scheduler, recorders)"
        width = max([len(rest_label), *(len(r[0]) for r in rows)])
        lines = [f"{'block':<{width}}  {'share':>7}  {'µs/call':>9}  {'calls':>9}"]
        spent = 0.0
        for name, share, per_call, calls in rows:
            spent += share
            lines.append(f"{name:<{width}}  {share:>7.1%}  {per_call:>9.2f}  {calls:>9d}")
        rest = max(0.0, 1.0 - spent)
        lines.append(f"{rest_label:<{width}}  {rest:>7.1%}")
        lines.append(f"profiled run (interpreted loop, with timers): {wall_time:.3f} s wall time")
        return "\n".join(lines)


def attach_profiler(simulator: Simulator) -> Profiler:
    """Time every kernel call of ``simulator``'s next runs; returns the gathering profiler.

    The simulator must run the interpreted loop (``Simulator(..., fused=False)``):
    the fused fast path inlines the blocks, so there is no call to time.
    """
    if getattr(simulator, "fused_source", None) is not None:
        raise ValueError(
            "profile a Simulator built with fused=False (the fused loop inlines blocks)"
        )
    profiler = Profiler(simulator)
    plan = simulator.plan
    wrapped: dict[tuple[int, str], object] = {}
    seen: set[int] = set()
    for tick in [*plan.startup, *plan.phases]:
        if id(tick) in seen:
            continue
        seen.add(id(tick))
        tick.outputs[:] = [
            (index, _wrap(wrapped, profiler.timings[index], "output", fn), get, lo, hi)
            for index, fn, get, lo, hi in tick.outputs
        ]
        tick.updates[:] = [
            (index, _wrap(wrapped, profiler.timings[index], "update", fn), get)
            for index, fn, get in tick.updates
        ]
    return profiler


def _wrap(cache: dict, timing: BlockTiming, kind: str, fn):
    key = (id(timing), kind)
    if key not in cache:
        cache[key] = _timed_output(fn, timing) if kind == "output" else _timed_update(fn, timing)
    return cache[key]


def _timed_output(fn, timing: BlockTiming):
    clock = time.perf_counter

    def timed(t, state, inputs):
        start = clock()
        try:
            return fn(t, state, inputs)
        finally:
            timing.output_time += clock() - start
            timing.output_calls += 1

    return timed


def _timed_update(fn, timing: BlockTiming):
    clock = time.perf_counter

    def timed(t, state, inputs):
        start = clock()
        try:
            return fn(t, state, inputs)
        finally:
            timing.update_time += clock() - start
            timing.update_calls += 1

    return timed


def _wrapper_overhead(samples: int = 20000) -> float:
    """Seconds a timed wrapper adds to a call of a function that does nothing."""
    timing = BlockTiming("calibration")
    timed = _timed_output(lambda t, s, u: None, timing)
    for _ in range(samples):
        timed(0.0, (), ())
    return timing.output_time / samples
