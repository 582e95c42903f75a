"""A Figure 1 sweep for its metrics alone, against as many hand-written numba runs.

Run: ``python benchmarks/bench_sweep.py [--members 10000] [--chunk 256] [--workers 2]
[--quick] [--tiny]``.

The sweep is ``diagrams/figure1_robustness.yaml`` (10 s per member, its four
metrics, no signal kept) over a ke x m2 grid of ``--members`` points (a square
grid, rounded). Measured in this one run, on this machine, in CPU seconds (this
process and its children) and wall seconds:

1. **hand**: the hand loop of ``bench_figure1`` under ``numba.njit``
   (``bench_compiled``'s module), one run per member with the member's ke and
   m2, the members split over ``--workers`` processes: the time of the runs
   alone (the slowest process) and of the whole (processes started, numba
   imported, the loop loaded from numba's cache);
2. **one chunk** of ``--chunk`` members in this process, its program loaded:
   as a sweep runs it (``run_chunk``: the metrics reduced as the rows come) and
   as it ran before (the same members run keeping every row of the signals the
   metrics read, reduced at the end: ``Simulator.run`` + ``evaluate_metrics``),
   each with the peak of the memory allocated while it runs (tracemalloc, which
   counts numpy's arrays) and the largest difference between their metrics;
3. **chunks one after the other** in this process (``run_chunk`` on every task,
   ``threads=1``): the members runs' own time, with no distribution (not with
   ``--quick``);
4. **sweep, N workers**: ``run_sweep`` on a local cluster of 1 (not with
   ``--quick``) and ``--workers`` worker processes, results written to a Zarr
   store, cluster start-up included; each worker loads the chunk's program from
   the compile cache (made in 2.) once.

Goals (issue 20): the sweep on 2 workers <= 40 s for 10,000 members, about
1.6x the hand runs (the limit); a chunk's memory <= 10 MB. ``--tiny`` runs 64
members of 1 s in chunks of 16, to check that the script runs (no goal).
Compiled programs go to ``$BLOCKS_CACHE_DIR``, else a fresh temporary folder
(removed at the end).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

DIAGRAM = ROOT / "diagrams" / "figure1_robustness.yaml"


def plan_for(members: int, chunk: int, duration: float | None = None):
    from blocks.sweep.plan import plan_sweep

    side = max(1, round(math.sqrt(members)))
    sets = [f"ke={{logspace: [2, 5, {side}]}}", f"m2={{linspace: [0.5, 3.0, {side}]}}"]
    return plan_sweep(DIAGRAM, sets=sets, chunk=chunk, threads=1, duration=duration)


def cpu() -> float:
    """CPU seconds of this process and of its children that ended."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


class Clock:
    """Wall and CPU seconds of a ``with`` block."""

    def __enter__(self) -> Clock:
        self.wall, self.cpu = time.perf_counter(), cpu()
        return self

    def __exit__(self, *exc) -> None:
        self.wall, self.cpu = time.perf_counter() - self.wall, cpu() - self.cpu


# -- 1. the hand-written baseline ---------------------------------------------------------------


def hand_inputs(plan, folder: Path) -> Path:
    """The hand loop's coefficients for Figure 1 and each member's ke and m2, in a JSON file."""
    import bench_compiled
    import bench_figure1

    from blocks.diagram_file import load_diagram

    f = load_diagram(DIAGRAM, duration=plan.duration)
    base = list(bench_figure1.coefficients(bench_figure1.scenario_of(f)))
    values = plan.values_between(0, plan.members)
    (folder / f"{bench_compiled.HAND_MODULE}.py").write_text(bench_compiled.hand_module_source())
    inputs = folder / "hand_inputs.json"
    inputs.write_text(
        json.dumps(
            {
                "coefficients": base,
                "ticks": round(plan.duration / f.base_step) + 1,
                "ke": values["ke"].tolist(),
                "m2": values["m2"].tolist(),
            }
        )
    )
    return inputs


def hand_worker(inputs: Path, part: int, parts: int) -> None:
    """Run this process's share of the members by hand; print the runs' time as JSON."""
    import bench_compiled
    import numpy as np

    data = json.loads(inputs.read_text())
    hand = bench_compiled.import_hand(inputs.parent)
    c = list(data["coefficients"])
    n = data["ticks"]
    log = np.empty((n, 28))
    hand.hand_loop(n, tuple(c), log)  # loaded from numba's cache (or compiled) here
    started, clock = time.perf_counter(), time.process_time()
    for i in range(part, len(data["ke"]), parts):
        c[6], c[3] = data["ke"][i], data["m2"][i]  # ke, m2: see bench_figure1.coefficients
        hand.hand_loop(n, tuple(c), np.empty((n, 28)))
    print(json.dumps({"runs_s": time.perf_counter() - started,
                      "runs_cpu_s": time.process_time() - clock}))  # fmt: skip


def hand_runs(inputs: Path, workers: int) -> dict:
    """Every member by hand, over ``workers`` processes at once."""
    # The loop compiled once, here, into numba's cache, as the sweep's program is.
    subprocess.run([sys.executable, __file__, "--hand-worker", str(inputs), "0", str(2**30)],
                   check=True, capture_output=True)  # fmt: skip
    with Clock() as clock:
        processes = [
            subprocess.Popen(
                [sys.executable, __file__, "--hand-worker", str(inputs), str(k), str(workers)],
                stdout=subprocess.PIPE,
                text=True,
            )
            for k in range(workers)
        ]
        outputs = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in processes]
    return {
        "wall": clock.wall,
        "cpu": clock.cpu,
        "runs_wall": max(o["runs_s"] for o in outputs),
        "runs_cpu": sum(o["runs_cpu_s"] for o in outputs),
    }


# -- 2. one chunk, now and before ---------------------------------------------------------------


def chunk_now(task):
    from blocks.sweep.chunk import run_chunk

    result = run_chunk(task)
    assert not any(result.errors), result.errors
    return result.metrics


def chunk_before(task):
    """The chunk as it ran before: one members run keeping every row the metrics read."""
    import numpy as np

    from blocks.engine.members import Members
    from blocks.engine.simulator import Simulator
    from blocks.sweep.chunk import _load, with_recorder
    from blocks.sweep.metrics import evaluate_metrics, parse_metric, signal_names

    metrics = {name: parse_metric(text) for name, text in task.metrics.items()}
    needed = sorted(set().union(*(signal_names(e) for e in metrics.values())))
    overrides = dict(task.overrides) | {n: Members(v.tolist()) for n, v in task.values.items()}
    file = _load(task, overrides)
    sim = Simulator(with_recorder(file.diagram, needed), base_step=file.base_step, threads=1)
    results = sim.run(task.duration)
    signals = {name: np.asarray(results[name]) for name in needed}
    values, failed = evaluate_metrics(metrics, signals, results.t, file.parameters, task.members)
    assert not failed, failed
    return values


def measured(function, task) -> tuple[dict, float, float, float]:
    """``function(task)``'s value, CPU s, wall s and the peak of memory allocated (MB)."""
    function(task)  # the program loaded, lazy imports done
    tracemalloc.start()
    try:
        with Clock() as clock:
            value = function(task)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    best_cpu, best_wall = clock.cpu, clock.wall
    for _ in range(2):  # timings without tracemalloc's bookkeeping
        with Clock() as clock:
            function(task)
        best_cpu, best_wall = min(best_cpu, clock.cpu), min(best_wall, clock.wall)
    return value, best_cpu, best_wall, peak / 1e6


def largest_difference(a: dict, b: dict) -> tuple[float, list[str]]:
    """The largest relative difference between two chunks' metrics, and those not bit-equal."""
    import numpy as np

    worst, differ = 0.0, []
    for name in a:
        if not np.array_equal(a[name], b[name], equal_nan=True):
            differ.append(name)
            scale = np.maximum(np.abs(b[name]), 1e-300)
            worst = max(worst, float(np.nanmax(np.abs(a[name] - b[name]) / scale)))
    return worst, differ


# -- 3. and 4. the chunks in this process, and the sweep ----------------------------------------


def sequential(plan) -> Clock:
    from blocks.sweep.chunk import run_chunk

    with Clock() as clock:
        for task in plan.tasks:
            run_chunk(task)
    return clock


def sweep(plan, workers: int, folder: Path) -> tuple[Clock, list[float], float]:
    from blocks.sweep.distributed import run_sweep
    from blocks.sweep.store import SweepStore

    out = folder / f"sweep-{workers}"
    store = SweepStore.create(out, plan)
    with Clock() as clock:
        summary = run_sweep(plan, store, workers=workers)
    assert summary.complete and summary.done == plan.members and not summary.failed, summary
    markers = [json.loads(marker.read_text()) for marker in (out / "chunks").glob("*.json")]
    shutil.rmtree(out)
    return clock, [m["seconds"] for m in markers], sum(m["cpu_seconds"] for m in markers)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--members", type=int, default=10_000)
    parser.add_argument("--chunk", type=int, default=256)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="skip 3. and the 1-worker sweep")
    parser.add_argument("--tiny", action="store_true", help="64 members of 1 s: a smoke test")
    parser.add_argument("--hand-worker", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.hand_worker:
        inputs, part, parts = args.hand_worker
        hand_worker(Path(inputs), int(part), int(parts))
        return 0
    duration = None
    if args.tiny:
        args.members, args.chunk, duration = 64, 16, 1.0
    root = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    if not os.environ.get("BLOCKS_CACHE_DIR"):
        (root / "cache").mkdir(mode=0o700)
        os.environ["BLOCKS_CACHE_DIR"] = str(root / "cache")
    cache = Path(os.environ["BLOCKS_CACHE_DIR"])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report(args, duration, root, cache)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return 0


def report(args, duration: float | None, root: Path, cache: Path) -> None:
    plan = plan_for(args.members, args.chunk, duration)
    n, workers = plan.members, args.workers
    print(f"Figure 1, {plan.duration:g} s per member, {n} members in {len(plan.tasks)} chunks "
          f"of {args.chunk}; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}; "
          f"compile cache {cache}")  # fmt: skip

    hand_folder = root / "hand"
    hand_folder.mkdir()
    hand = hand_runs(hand_inputs(plan, hand_folder), workers)
    processes = f"{workers} process{'es' if workers > 1 else ''}"
    print(f"1. hand numba, {n} runs on {processes}: runs {hand['runs_wall']:.1f} s wall "
          f"({hand['runs_cpu']:.1f} s CPU); whole {hand['wall']:.1f} s wall, "
          f"{hand['cpu']:.1f} s CPU (processes started, numba imported)")  # fmt: skip

    with Clock() as first:
        chunk_now(plan.tasks[0])  # compiles the program into the cache (or loads it)
    print(f"   the chunk's program compiled or loaded: {first.wall:.1f} s wall")
    task = plan.tasks[0]
    now, now_cpu, now_wall, now_mb = measured(chunk_now, task)
    before, before_cpu, before_wall, before_mb = measured(chunk_before, task)
    worst, differ = largest_difference(now, before)
    print(f"2. one chunk of {task.members}: {now_cpu:.2f} s CPU ({now_wall:.2f} s wall), "
          f"{now_mb:.1f} MB at most; before: {before_cpu:.2f} s CPU ({before_wall:.2f} s wall), "
          f"{before_mb:.1f} MB at most (goal <= 10 MB: "
          f"{'met' if now_mb <= 10 else 'MISSED'})")  # fmt: skip
    print(f"   metrics now vs before: bit-equal but {differ or 'none'}; largest relative "
          f"difference {worst:.1e}")  # fmt: skip

    if not args.quick:
        seq = sequential(plan)
        print(f"3. the chunks one after the other, one process: {seq.wall:.1f} s wall, "
              f"{seq.cpu:.1f} s CPU, {n / seq.wall:.1f} members/s")  # fmt: skip
    for count in [workers] if args.quick or workers == 1 else [1, workers]:
        clock, seconds, chunks_cpu = sweep(plan, count, root)
        print(f"4. sweep, {count} worker{'s' if count > 1 else ''}: {clock.wall:.1f} s wall, "
              f"{clock.cpu:.1f} s CPU, {n / clock.wall:.1f} members/s, "
              f"{clock.wall / hand['wall']:.2f}x the hand runs' whole, "
              f"{clock.wall / hand['runs_wall']:.2f}x their runs, "
              f"{clock.cpu / hand['cpu']:.2f}x their CPU; the chunks took "
              f"{min(seconds):.2f} to {max(seconds):.2f} s wall in the workers, "
              f"{chunks_cpu:.1f} s CPU in all")  # fmt: skip
    print(f"load average now {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    sys.exit(main())
