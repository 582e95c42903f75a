"""The continuous Figure 1 as a user runs it, whole command, against scipy alone.

Run: ``python benchmarks/bench_continuous_command.py [--rounds N] [--tiny]``.

Each round, interleaved, in child processes whose CPU time (user + system,
``resource.getrusage`` of the children) is measured from process start:

1. ``blocks run diagrams/figure1_continuous.yaml --no-plots`` on the default
   engine with a cold compile cache (an empty ``BLOCKS_CACHE_DIR``): the file's
   solver (dopri5, rtol 1e-8, atol 1e-10), 10 s recorded at 1 ms;
2. the baseline, ``benchmarks/scipy_figure1_continuous.py``: ``solve_ivp`` (DOP853)
   of the hand-written numpy right-hand side of ``tests/figure1/reference.py``, at
   the same tolerances, its rows on the same grid from ``t_eval``, saved as a run's
   results are.

Goals (issue 20): CPU ≤ 2× the baseline's, right-hand-side evaluations ≤ 1.5× its
``nfev``, and the end effector within 1e-9 m of a tight solve (the reference at
rtol 1e-13, atol 1e-15), which both are measured against. The ratio is per round,
and the table gives its median. ``--tiny``: 50 ms of simulated time, one round (a
smoke test; its figures mean nothing).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
DIAGRAM = ROOT / "diagrams" / "figure1_continuous.yaml"
BASELINE = HERE / "scipy_figure1_continuous.py"


def child_cpu(command: list[str], env: dict[str, str]) -> tuple[float, bytes]:
    """Run ``command`` to its end: the CPU seconds it and its children took, its output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(command, env=env, capture_output=True, cwd=ROOT)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        what, why = " ".join(command[1:3]), done.stderr.decode(errors="replace")
        raise RuntimeError(f"{what} failed:\n{why}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), done.stdout


def blocks_round(folder: Path, duration: float) -> tuple[float, dict, Path]:
    """The whole ``blocks run`` on a cold cache: CPU s, metadata.json, the results file."""
    out = folder / "run"
    env = {**os.environ, "BLOCKS_CACHE_DIR": str(folder / "cache"), "PYTHONDONTWRITEBYTECODE": "1"}
    command = [sys.executable, "-m", "blocks", "run", str(DIAGRAM), "--no-plots", "--out",
               str(out), "--duration", repr(duration)]  # fmt: skip
    cpu, _ = child_cpu(command, env)
    metadata = json.loads((out / "metadata.json").read_text())
    return cpu, metadata, out / "results.npz"


def scipy_round(folder: Path, duration: float, solver: dict, grid: float) -> tuple[float, dict]:
    """The baseline's whole command: CPU s and the line of JSON it printed."""
    out = folder / "scipy.npz"
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    command = [sys.executable, str(BASELINE), str(out), "--duration", repr(duration),
               "--rtol", repr(solver["rtol"]), "--atol", repr(solver["atol"]),
               "--grid", repr(grid)]  # fmt: skip
    cpu, printed = child_cpu(command, env)
    return cpu, {**json.loads(printed), "file": out}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--tiny", action="store_true", help="50 ms, one round (a smoke test)")
    options = parser.parse_args(argv)
    rounds = 1 if options.tiny else options.rounds

    from blocks.diagram_file.loader import load_diagram
    from tests.figure1 import reference

    loaded = load_diagram(DIAGRAM)
    duration = 0.05 if options.tiny else loaded.duration
    solver = {"rtol": loaded.solver.rtol, "atol": loaded.solver.atol}
    print(f"continuous Figure 1, whole command, cold cache: {duration:g} s on a "
          f"{loaded.base_step * 1e3:g} ms grid, {loaded.solver.method} rtol {solver['rtol']:g} "
          f"atol {solver['atol']:g}; baseline scipy DOP853, same tolerances")  # fmt: skip
    tight = reference.solve(duration, rtol=1e-13, atol=1e-15)
    ratios, blocks_cpu, scipy_cpu = [], [], []
    with tempfile.TemporaryDirectory(prefix="blocks-bench-") as scratch:
        for r in range(rounds):
            folder = Path(scratch) / f"round{r}"
            folder.mkdir()
            b_cpu, metadata, results = blocks_round(folder, duration)
            s_cpu, baseline = scipy_round(folder, duration, solver, loaded.base_step)
            ratios.append(b_cpu / s_cpu)
            blocks_cpu.append(b_cpu)
            scipy_cpu.append(s_cpu)
            print(f"  round {r + 1}: blocks {b_cpu:.2f} s CPU, scipy {s_cpu:.2f} s; "
                  f"ratio {b_cpu / s_cpu:.2f}")  # fmt: skip
        with np.load(results) as found:
            t, x_blocks = found["t"], found["arm.x"]
        with np.load(baseline["file"]) as found:
            x_scipy = found["x"]
    x_tight = tight.position(t)
    run = metadata["solver"]
    evaluations = run["rhs_evaluations"]
    print(f"  blocks ({metadata['engine']} engine): median {statistics.median(blocks_cpu):.2f} s "
          f"CPU; {run['steps']} steps, {evaluations} evaluations; "
          f"max |x - x_tight| {np.abs(x_blocks - x_tight).max():.1e} m")  # fmt: skip
    print(f"  scipy: median {statistics.median(scipy_cpu):.2f} s CPU; "
          f"{baseline['evaluations']} evaluations; "
          f"max |x - x_tight| {np.abs(x_scipy - x_tight).max():.1e} m")  # fmt: skip
    print(f"  blocks / scipy: CPU {statistics.median(ratios):.2f} (median of {rounds}; "
          f"goal <= 2), evaluations {evaluations / baseline['evaluations']:.2f} "
          f"(goal <= 1.5)")  # fmt: skip


if __name__ == "__main__":
    main()
