"""Scheduler overhead: microseconds per block per tick on a chain of trivial blocks.

Run: ``python benchmarks/bench_engine.py [--tiny]``. The chain passes one float through
N blocks whose output returns its input unchanged, so what is measured is the
scheduler's own work per block (read inputs, call, store outputs, the per-tick
finite check). The baseline, measured in the same run, is a hand-written loop
making the same N Python calls per tick with no scheduler; the report gives
the interpreted loop (``engine="interpreted"``) and the generated Python loop
(``engine="python"``) against it. Goal: at most 2 µs per block per tick. The
compiled engine on a chain of gains: ``benchmarks/bench_compiled.py``.
"""

from __future__ import annotations

import argparse
import time

from blocks import Block, Diagram, Simulator
from blocks.library import Constant


class Passthrough(Block):
    """y = u: the cheapest block there is."""

    def __init__(self) -> None:
        super().__init__(inputs={"u": 1}, outputs={"y": 1})

    def output(self, t, state, inputs):
        return inputs


def chain(n: int) -> Diagram:
    d = Diagram("chain")
    d.add("src", Constant(1.0))
    previous = "src.y"
    for i in range(n):
        d.add(f"b{i}", Passthrough())
        d.connect(previous, f"b{i}.u")
        previous = f"b{i}.y"
    d.record(previous)
    return d


def hand_loop(n_blocks: int, n_ticks: int) -> float:
    """The same calls without a scheduler: y = f(t, (), [y]) for each block, each tick."""
    fns = [Passthrough().output for _ in range(n_blocks)]
    started = time.perf_counter()
    log = []
    for k in range(n_ticks):
        t = k * 0.001
        y = [(1.0,)]
        for f in fns:
            y = f(t, (), y)
        log.append(y[0])
    return time.perf_counter() - started


def best_of(repeats: int, fn) -> float:
    return min(fn() for _ in range(repeats))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--blocks", type=int, default=100)
    parser.add_argument("--duration", type=float, default=10.0, help="s at a 1 ms step")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--tiny", action="store_true", help="3 blocks, 10 ticks (a smoke test)")
    args = parser.parse_args(argv)
    if args.tiny:
        args.blocks, args.duration, args.repeats = 3, 0.009, 1

    diagram = chain(args.blocks)
    interpreted = Simulator(diagram, base_step=0.001, engine="interpreted")
    generated = Simulator(diagram, base_step=0.001, engine="python")
    n_ticks = generated.ticks_for(args.duration)
    baseline = best_of(args.repeats, lambda: hand_loop(args.blocks, n_ticks))
    per_base = baseline / n_ticks / args.blocks * 1e6
    print(f"chain of {args.blocks} blocks (y = u), {n_ticks} ticks")
    print(f"  bare calls:       {baseline:.3f} s  = {per_base:.3f} us per call")
    for label, sim in (("interpreted loop", interpreted), ("generated Python loop", generated)):
        elapsed = best_of(args.repeats, lambda sim=sim: _timed(sim, args.duration))
        per_block = elapsed / n_ticks / (args.blocks + 1) * 1e6
        print(
            f"  {label}: {elapsed:.3f} s  = {per_block:.3f} us per block per tick (goal <= 2), "
            f"{elapsed / baseline:.2f} x the bare calls"
        )


def _timed(sim: Simulator, duration: float) -> float:
    started = time.perf_counter()
    sim.run(duration)
    return time.perf_counter() - started


if __name__ == "__main__":
    main()
