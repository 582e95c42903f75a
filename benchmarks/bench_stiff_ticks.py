"""Van der Pol at μ = 1000 with radau and bdf over 1 s ticks, against scipy's single call.

Run: ``python benchmarks/bench_stiff_ticks.py [--duration S] [--tiny]``.

The oscillator x'' = μ(1 − x²)x' − x from (2, 0) is a diagram of one continuous
block (``tests/engine/continuous_blocks.Stiff``) recorded on a 1 s grid, run on
the default engine with ``radau`` and ``bdf`` (scipy's implicit methods, which
the engine steps across the ticks where nothing the block reads changes). The
baseline, in this process: ``solve_ivp`` with the same method and tolerances,
one call over the whole run, its rows on the same grid from ``t_eval``.

Both count every call of the right-hand side (the Jacobian's finite differences
included, which scipy's ``nfev`` leaves out), and both are measured against a
tight solve (Radau, rtol = atol = 1e-12) at the grid's times. Goals (issue 20):
evaluations ≤ 2× the baseline's and error ≤ 2× its error. CPU time is reported
(``time.process_time``; the engine's right-hand side is the block's own Python
code, the baseline's a plain function). A run's end is no step's end, so its last
row is a step's dense output where scipy's single call lands a step on it; over a
long run other rows dominate the error. ``--tiny``: 20 s (a smoke test; its figures
mean nothing).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

MU = 1000.0
RTOL, ATOL = 1e-6, 1e-8
TICK = 1.0  # s
METHODS = {"radau": "Radau", "bdf": "BDF"}


def counted_rhs() -> tuple:
    """Van der Pol's right-hand side and the list whose first entry counts its calls."""
    calls = [0]

    def f(t: float, y: np.ndarray) -> list[float]:
        calls[0] += 1
        return [y[1], MU * (1.0 - y[0] * y[0]) * y[1] - y[0]]

    return f, calls


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3000.0)
    parser.add_argument("--tiny", action="store_true", help="20 s (a smoke test)")
    options = parser.parse_args(argv)
    duration = 20.0 if options.tiny else options.duration

    from scipy.integrate import solve_ivp

    from blocks import Diagram, Simulator
    from blocks.engine.continuous import SolverOptions
    from tests.engine.continuous_blocks import Stiff

    grid = np.arange(round(duration / TICK) + 1) * TICK
    f, _ = counted_rhs()
    tight = solve_ivp(f, (0.0, duration), [2.0, 0.0], method="Radau", rtol=1e-12, atol=1e-12,
                      t_eval=grid).y[0]  # fmt: skip
    print(f"Van der Pol, mu = {MU:g}: {duration:g} s over {TICK:g} s ticks, rtol {RTOL:g}, "
          f"atol {ATOL:g}; errors in x against Radau at rtol 1e-12 on the grid")  # fmt: skip
    for method, name in METHODS.items():
        diagram = Diagram("vdp")
        diagram.add("p", Stiff(MU))
        diagram.record("p.y")
        sim = Simulator(diagram, base_step=TICK, solver=SolverOptions(method, RTOL, ATOL))
        started = time.process_time()
        results = sim.run(duration)
        blocks_cpu = time.process_time() - started
        solver = results.metadata["solver"]
        blocks_error = np.abs(results["p.y"][:, 0] - tight).max()

        f, calls = counted_rhs()
        started = time.process_time()
        one = solve_ivp(f, (0.0, duration), [2.0, 0.0], method=name, rtol=RTOL, atol=ATOL,
                        t_eval=grid)  # fmt: skip
        scipy_cpu = max(time.process_time() - started, 1e-6)  # (a tiny run may take ~0)
        scipy_error = max(np.abs(one.y[0] - tight).max(), 1e-300)
        evaluations = solver["rhs_evaluations"] / calls[0]
        print(f"  {method}: blocks ({results.metadata['engine']} engine) {solver['steps']} "
              f"steps, {solver['rhs_evaluations']} evaluations, error {blocks_error:.1e}, "
              f"{blocks_cpu:.2f} s CPU; scipy's single call {calls[0]} evaluations, "
              f"error {scipy_error:.1e}, {scipy_cpu:.2f} s CPU")  # fmt: skip
        print(f"  {method} blocks / scipy: evaluations {evaluations:.2f} (goal <= 2), error "
              f"{blocks_error / scipy_error:.2f} (goal <= 2), CPU "
              f"{blocks_cpu / scipy_cpu:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
