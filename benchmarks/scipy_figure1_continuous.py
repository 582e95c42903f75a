"""The continuous Figure 1 as one would write it with scipy alone: bench_continuous's baseline.

Run: ``python benchmarks/scipy_figure1_continuous.py OUT.npz [--duration S] [--rtol R]
[--atol A] [--grid S]``.

``scipy.integrate.solve_ivp`` (DOP853) of the hand-written numpy right-hand side of
``tests/figure1/reference.py`` (the closed loop from model.md, no block library),
the wall's crossings as terminal events (the solve restarts 1e-12 s past each,
from the dense output there, as the reference does: restarted on the crossing
itself, the surface is still about zero and fires again at once), the rows on
the recording grid from ``t_eval`` (the solver's dense output), saved with
``numpy.savez`` as a run's results are. It prints one line of JSON: the rows, the
right-hand-side evaluations (``nfev``: DOP853's dense output included) and the
crossing times.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def solve(duration: float, rtol: float, atol: float, grid: float) -> dict:
    """The rows (t, states, x) on the grid, the evaluations and the crossings."""
    from scipy.integrate import solve_ivp

    from tests.figure1 import reference

    p = {**reference.SCENARIO}
    times = np.arange(round(duration / grid) + 1) * grid

    def crossing(t, s, p):
        return reference.forward_kinematics(s[0:2], p)[0] - p["x1e"]

    crossing.terminal = True
    t0, s0 = 0.0, reference.initial_state(p)
    rows, evaluations, crossings = [], 0, []
    while True:
        wanted = times[(times >= t0) & (times <= duration)]
        sol = solve_ivp(reference.rhs, (t0, duration), s0, method="DOP853", rtol=rtol,
                        atol=atol, args=(p,), events=crossing, t_eval=wanted,
                        dense_output=True)  # fmt: skip
        if sol.status == -1:
            raise RuntimeError(sol.message)
        evaluations += sol.nfev
        rows.append(sol.y.T.reshape(-1, s0.size))
        if sol.status != 1:
            break
        crossings.append(float(sol.t_events[0][0]))
        t0 = crossings[-1] + 1e-12  # just past the crossing, so that it does not fire again
        s0 = sol.sol(t0)
    states = np.concatenate(rows)
    x = np.array([reference.forward_kinematics(s[0:2], p) for s in states])
    return {"t": times[: len(states)], "states": states, "x": x, "evaluations": evaluations,
            "crossings": crossings}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--rtol", type=float, default=1e-8)
    parser.add_argument("--atol", type=float, default=1e-10)
    parser.add_argument("--grid", type=float, default=0.001)
    options = parser.parse_args(argv)
    found = solve(options.duration, options.rtol, options.atol, options.grid)
    np.savez(options.out, t=found["t"], states=found["states"], x=found["x"])
    print(json.dumps({"rows": len(found["t"]), "evaluations": found["evaluations"],
                      "crossings": found["crossings"]}))  # fmt: skip


if __name__ == "__main__":
    main()
