"""The sample-time study of figure1_robustness.yaml: ``python -m tests.figure1.robustness``.

For walls of 1,000, 10,000 and 100,000 N/m (m2 = 1 kg) and sample times from
0.25 to 64 ms, it puts two answers side by side and draws
``docs/figures/theory-robustness-sample-time.png``:

* **simulated**: a sweep of the diagram (``plan_sweep`` and ``run_chunk``, the
  same code as ``blocks sweep``, run here in one process): did the 10 s run
  complete, and how large is the contact force's swing after contact;
* **predicted**: the poles of the sampled closed loop linearized in contact at
  t = 8 s (``blocks analyze --closed-loop --at 8``, :func:`linearize_loop`),
  as the growth rate of the largest one, σ = ln(max |z|) / Ts (1/s): negative
  is stable, and it compares sample times (a pole at 0.9999 is slow at 1 ms and
  fast at 0.01 ms). The adaptation's θ̂ integrators sit at z = 1 for every sample
  time, a marginal mode that says nothing of the sample time: they are left out.

It prints the table the docs give. Neither part is in the test suite (about a
minute of runs); ``tests/sweep`` and ``tests/analysis`` test the two tools.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from blocks.analysis.linearize import linearize_loop
from blocks.diagram_file import load_diagram
from blocks.engine.results import write_atomic
from blocks.errors import BlocksError
from blocks.sweep.chunk import run_chunk
from blocks.sweep.plan import plan_sweep

DIAGRAM = Path(__file__).parents[2] / "diagrams" / "figure1_robustness.yaml"
OUT = Path(__file__).parents[2] / "docs" / "figures" / "theory-robustness-sample-time.png"
WALLS = (1e3, 1e4, 1e5)  # N/m
SAMPLE_TIMES = (0.25e-3, 0.5e-3, 1e-3, 2e-3, 4e-3, 8e-3, 16e-3, 32e-3, 64e-3)  # s
#: Poles this close to z = 1 are the adaptation's marginal modes.
MARGINAL = 1e-6


def simulated() -> dict[tuple[float, float], tuple[str, float]]:
    """(ke, Ts) -> (how the run ended, the largest |F1| after contact in N)."""
    sets = [
        "m2=1",
        f"ke={{values: {list(WALLS)}}}",
        f"dt={{values: {list(SAMPLE_TIMES)}}}",
    ]
    plan = plan_sweep(DIAGRAM, sets=sets, engine="auto")
    found = {}
    ke_of, dt_of = plan.coordinates["ke"], plan.coordinates["dt"]
    for task in plan.tasks:
        result = run_chunk(task)
        for k, member in enumerate(range(task.start, task.stop)):
            error = result.errors[k]
            ended = "completed" if error is None else f"failed: {error.splitlines()[0][:60]}"
            key = (float(ke_of[member]), float(dt_of[member]))
            found[key] = (ended, float(result.metrics["F_max"][k]))
    return found


def predicted(ke: float, ts: float) -> float:
    """σ = ln(max |z|) / Ts (1/s) of the loop's poles in contact at t = 8 s, z = 1 left out."""
    loaded = load_diagram(DIAGRAM, overrides={"ke": ke, "dt": ts, "m2": 1.0})
    try:
        lin = linearize_loop(loaded.diagram, at=8.0, base_step=loaded.base_step)
    except BlocksError:
        return float("nan")  # the run does not reach t = 8 s
    poles = np.linalg.eigvals(lin.A)
    largest = float(np.max(np.abs(poles[np.abs(poles - 1.0) > MARGINAL]), initial=0.0))
    return math.log(largest) / ts if largest > 0 else -math.inf


def main() -> None:
    runs = simulated()
    figure = Figure(figsize=(8.0, 5.0), layout="constrained")
    FigureCanvasAgg(figure)
    ax = figure.subplots()
    print("| ke (N/m) | " + " | ".join(f"{ts * 1e3:g} ms" for ts in SAMPLE_TIMES) + " |")
    print("|---" * (len(SAMPLE_TIMES) + 1) + "|")
    for ke in WALLS:
        rho = [predicted(ke, ts) for ts in SAMPLE_TIMES]
        line = ax.plot(np.array(SAMPLE_TIMES) * 1e3, rho, marker="o", label=f"ke = {ke:g} N/m")
        cells = []
        for ts, r in zip(SAMPLE_TIMES, rho, strict=True):
            ended, force = runs[(ke, ts)]
            mark = "o" if ended == "completed" else "x"
            ax.plot(ts * 1e3, r if np.isfinite(r) else 0.0, mark, color=line[0].get_color(),
                    markersize=11, fillstyle="none")  # fmt: skip
            state = f"{force:.3g} N" if ended == "completed" else "failed"
            cells.append(f"{r:+.3g} / {state}")
        print(f"| {ke:g} | " + " | ".join(cells) + " |")
    ax.axhline(0.0, color="0.3", linestyle="--", linewidth=1.0, label="σ = 0: |z| = 1")
    ax.set_xscale("log")
    ax.set_xlabel("sample time Ts (ms)")
    ax.set_yscale("symlog", linthresh=0.1)
    ax.set_ylabel("σ = ln(max |z|) / Ts at t = 8 s (1/s; z = 1 left out)")
    ax.set_title(
        "Sampled Figure 1 in contact: predicted poles (lines) and simulated runs "
        "(ring: completed, cross: failed)",
        fontsize=9,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120)
    write_atomic(OUT, buffer.getvalue())
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
