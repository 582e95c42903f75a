"""What a first compile costs: per diagram, per traced node, per distinct block program.

Run: ``python benchmarks/bench_compile_cost.py [--tiny] [--sizes 10,100,1000,10000]``.

Every case is compiled in a fresh process with an empty cache folder of its own
(a cold cache), numba and python-control already imported there (their imports
are not the compile), and timed in CPU seconds of that process
(``time.process_time``): ``Simulator.prepare`` as a run calls it — tracing,
writing the sources, numba's compile, the cache's files. numba's compile
events say where the time went: the block programs compiled as functions of
their own (one per distinct structure), the chunks of straight-line block
programs, the driver (``tick_loop`` and the functions it chooses with).

1. A chain of N gains (the same block program N times): the cost against N, its
   fitted exponent (``log t = a + b log N``) and the cost per gain.
2. A chain of N first-order filters (an LTI block: an output and an update).
3. One gain of an n × n matrix (one block program, written out in a chunk): up to 8 × 8
   its 2 n² - n scalar nodes, beyond that (``arrays.SMALL``) a product of array nodes,
   emitted as loops: the cost per line and per traced node.
4. Figure 1 (``diagrams/figure1.yaml``): a real diagram whose every block program
   is distinct; and the continuous Figure 1 (``diagrams/figure1_continuous.yaml``),
   whose compile holds the solver's.

Then the cost model of ``auto`` (``blocks.engine.engines.COSTS``): the least-squares fit
of the discrete cases' CPU seconds to a fixed part, a part per line numba compiles and a
part per distinct block program compiled as a function of its own
(``numba_source.compile_work``), and, beside each case, what ``COSTS`` estimates.

The machine's load average is printed with the table: CPU seconds grow with it
(two cores shared by many processes run slower per instruction).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FIGURE1 = ROOT / "diagrams" / "figure1.yaml"
CONTINUOUS = ROOT / "diagrams" / "figure1_continuous.yaml"

#: The sizes of each case: normal and ``--tiny`` (a smoke test of the script).
SIZES = {
    "gains": ((10, 100, 1000, 10000), (2, 12)),
    "filters": ((10, 100, 1000), ()),
    "matrix": ((4, 8, 16, 24), (2,)),
    "figure1": ((1,), ()),
    "continuous": ((1,), ()),
}


def build(case: str, size: int):
    """The diagram of ``case`` at ``size`` and its base step (s)."""
    from blocks import Diagram
    from blocks.library import LTI, Gain, Sine

    if case in ("figure1", "continuous"):
        from blocks.diagram_file import load_diagram

        loaded = load_diagram(FIGURE1 if case == "figure1" else CONTINUOUS)
        return loaded.diagram, loaded.base_step
    d = Diagram(f"{case} {size}")
    if case == "matrix":
        d.add("src", Sine(1.0, 1.0, width=size))
        d.add("k", Gain([[1.0 + i + 0.1 * j for j in range(size)] for i in range(size)]))
        d.connect("src.y", "k.u")
        d.record("k.y")
        return d, 0.001
    import control

    d.add("src", Sine(1.0, 1.0))
    previous = "src.y"
    for i in range(size):
        if case == "gains":
            d.add(f"b{i}", Gain(1.0001))
        else:
            d.add(f"b{i}", LTI(control.tf([1.0], [0.1, 1.0]), dt=0.001))
        d.connect(previous, f"b{i}.u")
        previous = f"b{i}.y"
    d.record(previous)
    return d, 0.001


def worker(case: str, size: int) -> dict:
    """Compile ``case`` at ``size`` in this (fresh) process; what it cost, as JSON-able data."""
    import resource

    import control  # noqa: F401 - imported before the timing, as numba is
    import numba
    from numba.core import event

    from blocks import Simulator
    from blocks.engine.trace.diagram_trace import trace_plan
    from blocks.engine.trace.numba_source import compile_work

    @numba.njit
    def warm(x):  # numba's own first compile in a process, not the diagram's
        return x + 1.0

    warm(1.0)
    diagram, base_step = build(case, size)
    sim = Simulator(diagram, base_step=base_step, engine="compiled")
    trace_plan(sim.plan)  # the blocks' first traces import what they use (python-control)
    spent: dict[str, float] = {}
    stack: list[tuple[float, str]] = []

    class Spent(event.Listener):
        def on_start(self, ev):
            stack.append((time.process_time(), ev.data["dispatcher"].py_func.__name__))

        def on_end(self, ev):
            started, name = stack.pop()
            if not stack:  # numba's own functions compiled inside count for their caller
                kind = name.split("_")[0]
                spent[kind] = spent.get(kind, 0.0) + time.process_time() - started

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.process_time()
    with event.install_listener("numba:compile", Spent()):
        choice = sim.prepare(1000)
    cpu = time.process_time() - start
    loop = sim._runner.loop
    lines, programs = compile_work(sim._runner.trace)
    cut = loop.cut
    nodes = sum(len(g.nodes) for tick in cut.ticks for g in tick.groups)
    instances = sum(len(tick.groups) for tick in cut.ticks)
    return {
        "case": case,
        "size": size,
        "cpu_s": cpu,
        "hit": choice.cache_hit,
        "nodes": nodes,
        "block_programs": instances,
        "shared": loop.shared_programs,
        "chunks": loop.chunks,
        "chunk_lines": sum(text.count("\n") for text in _chunks(loop.source)),
        "spent": spent,
        "lines": lines,
        "programs": programs,
        "rss_mb": max(0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024,
    }


def _chunks(source: str) -> list[str]:
    """The chunk functions' texts in a loop's source."""
    parts = source.split("\ndef chunk_")[1:]
    return [part.split("\n\n\n")[0] for part in parts]


def run_worker(case: str, size: int, fresh_process: bool = True) -> dict:
    """:func:`worker` with an empty cache folder of its own, in a fresh process (or, for
    the smoke test, in this one)."""
    cache = Path(tempfile.mkdtemp(prefix="bench-compile-cost-"))
    cache.chmod(0o700)
    try:
        if not fresh_process:
            saved = os.environ.get("BLOCKS_CACHE_DIR")
            os.environ["BLOCKS_CACHE_DIR"] = str(cache)
            try:
                return worker(case, size)
            finally:
                if saved is None:
                    del os.environ["BLOCKS_CACHE_DIR"]
                else:
                    os.environ["BLOCKS_CACHE_DIR"] = saved
        env = {**os.environ, "BLOCKS_CACHE_DIR": str(cache)}
        out = subprocess.run(
            [sys.executable, str(Path(__file__).resolve()), "--worker", case, str(size)],
            capture_output=True,
            text=True,
            env=env,
            cwd=ROOT,
        )
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    if out.returncode != 0:
        raise RuntimeError(f"the {case} {size} worker failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def exponent(points: list[tuple[float, float]]) -> float:
    """The least-squares slope b of log t = a + b log n."""
    xs = [math.log(n) for n, _ in points]
    ys = [math.log(t) for _, t in points]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx if sxx else 0.0


def row(result: dict) -> str:
    spent = result["spent"]
    parts = ", ".join(f"{kind} {spent[kind]:.2f}" for kind in sorted(spent))
    return (
        f"  {result['case']:<8s}{result['size']:>7d}  {result['cpu_s']:7.2f} s  "
        f"{result['nodes']:>7d} nodes  {result['block_programs']:>6d} block programs "
        f"({result['shared']} shared, {result['chunks']} chunks of {result['chunk_lines']} "
        f"lines)  {result['rss_mb']:6.0f} MB   numba: {parts}"
    )


def fit(results: list[dict]) -> list[float] | None:
    """Least-squares (fixed s, s per line, s per distinct block program) of the results' CPU
    seconds, or None when they cannot tell the three apart."""
    import numpy as np

    a = np.array([[1.0, r["lines"], r["programs"]] for r in results])
    b = np.array([r["cpu_s"] for r in results])
    if len(results) < 3 or np.linalg.matrix_rank(a) < 3:
        return None
    return [float(v) for v in np.linalg.lstsq(a, b, rcond=None)[0]]


def print_model(results: dict[str, list[dict]]) -> None:
    """The fit of the discrete cases, and COSTS' estimate of every case beside its cost."""
    from blocks.engine.engines import COSTS

    discrete = [r for case, got in results.items() if case != "continuous" for r in got]
    fitted = fit(discrete)
    if fitted is not None:
        fixed, line, program = fitted
        print(f"  fitted: {fixed:.2f} s + {line * 1e3:.2f} ms a line + "
              f"{program * 1e3:.0f} ms a distinct block program")  # fmt: skip
    print(f"  COSTS: {COSTS.compile_fixed:.2f} s + {COSTS.compile_line * 1e3:.2f} ms a line + "
          f"{COSTS.compile_program * 1e3:.0f} ms a block program (+ "
          f"{COSTS.continuous_compile:.0f} s with a solver)")  # fmt: skip
    for case, got in results.items():
        for r in got:
            estimate = (COSTS.compile_fixed + COSTS.compile_line * r["lines"]
                        + COSTS.compile_program * r["programs"])  # fmt: skip
            if case == "continuous":
                estimate += COSTS.continuous_compile
            print(f"    {case:<10s}{r['size']:>6d}: {r['lines']:>6d} lines, "
                  f"{r['programs']} programs; measured {r['cpu_s']:6.2f} s, "
                  f"estimated {estimate:6.2f} s")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--tiny", action="store_true", help="the smallest sizes, in this process (a smoke test)"
    )
    parser.add_argument("--sizes", help="sizes of the chain of gains, comma-separated")
    parser.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args.worker[0], int(args.worker[1]))))
        return 0
    which = 1 if args.tiny else 0
    sizes = {case: list(both[which]) for case, both in SIZES.items()}
    if args.sizes:
        sizes["gains"] = [int(n) for n in args.sizes.split(",")]
    started = time.perf_counter()
    print(f"first compiles, cold cache, CPU s of a fresh process (numba imported); "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}; "
          f"NUMBA_OPT={os.environ.get('NUMBA_OPT', 'default')}")  # fmt: skip
    results: dict[str, list[dict]] = {}
    for case, ns in sizes.items():
        for n in ns:
            result = run_worker(case, n, fresh_process=not args.tiny)
            results.setdefault(case, []).append(result)
            print(row(result), flush=True)
    print()
    for case in ("gains", "filters"):
        got = results.get(case, [])
        if len(got) >= 2:
            points = [(r["size"], r["cpu_s"]) for r in got]
            (n0, t0), (n1, t1) = points[0], points[-1]
            print(f"  chain of {case}: fitted exponent {exponent(points):.2f}; "
                  f"{(t1 - t0) / (n1 - n0) * 1e3:.3f} ms per block beyond the first "
                  f"{n0}")  # fmt: skip
    written = [r for case in ("matrix", "figure1") for r in results.get(case, [])]
    if written:
        per_line = [1e3 * r["spent"].get("chunk", 0.0) / r["chunk_lines"] for r in written]
        per_node = [1e3 * r["spent"].get("chunk", 0.0) / r["nodes"] for r in written]
        print(f"  block programs written out in chunks (matrix gains, Figure 1): "
              f"{min(per_line):.2f}-{max(per_line):.2f} ms of numba per line, "
              f"{min(per_node):.2f}-{max(per_node):.2f} ms per traced node")  # fmt: skip
    shared = [
        r["spent"]["block"] / r["shared"]
        for got in results.values()
        for r in got
        if r["shared"] and "block" in r["spent"]
    ]
    if shared:
        print(f"  a distinct block program compiled as a function of its own: "
              f"{1e3 * min(shared):.0f}-{1e3 * max(shared):.0f} ms")  # fmt: skip
    drivers = [r["spent"].get("tick", 0.0) for got in results.values() for r in got]
    print(f"  the driver (tick_loop): {min(drivers):.2f}-{max(drivers):.2f} s")
    print_model(results)
    print(f"\n{time.perf_counter() - started:.0f} s in all; load average now "
          f"{os.getloadavg()[0]:.1f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
