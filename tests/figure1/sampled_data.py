"""The sampled loop against the continuous one: ``python -m tests.figure1.sampled_data``.

Draws ``docs/figures/theory-sampled-data.png`` and prints its table: for sample
times Ts from 0.25 to 8 ms, the largest distance over the 10 s between the end
effector of ``diagrams/figure1.yaml`` run at Ts (arm, filters and controller
all sampled at Ts) and of the continuous loop (the independent scipy solve of
``tests/figure1/reference.py`` at rtol 1e-11, which ``diagrams/figure1_continuous.yaml``
matches to 1e-6 m); then the sample time at which the sampled loop loses
stability, bracketed by runs to 0.1 ms.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from blocks.engine.results import write_atomic
from blocks.engine.simulator import Simulator
from blocks.errors import SimulationError
from tests.figure1 import reference
from tests.figure1.build import figure1

OUT = Path(__file__).parents[2] / "docs" / "figures" / "theory-sampled-data.png"
SAMPLE_TIMES = (0.25e-3, 0.5e-3, 1e-3, 2e-3, 4e-3, 8e-3)
#: A run whose end effector leaves the continuous one by more than this has lost the loop (m):
#: the arm then runs off (in practice the run stops at the arm's singularity first).
LOST = 0.2


def gap(ts: float, truth: reference.Reference, duration: float = 10.0) -> tuple[float, str]:
    """Largest |x_sampled − x_continuous| (m) of a run at ``ts``, and how the run ended."""
    try:
        results = Simulator(figure1(dt=ts), engine="python").run(duration)
        ended = "completed"
    except SimulationError as exc:
        results, ended = exc.results, f"stopped at t = {exc.time:.3f} s"
    if results is None or len(results.t) == 0:
        return math.inf, ended
    x = results["arm.x"]
    if not np.all(np.isfinite(x)):
        return math.inf, ended
    return float(np.max(np.linalg.norm(x - truth.position(results.t), axis=1))), ended


def stable(ts: float, truth: reference.Reference) -> bool:
    """Whether the loop sampled at ``ts`` stays with the continuous one over the 10 s."""
    distance, ended = gap(ts, truth)
    print(f"  Ts = {ts * 1e3:.2f} ms: {ended}, max distance {distance:.3g} m")
    return ended == "completed" and distance < LOST


def stability_limit(truth: reference.Reference, lo: float = 8e-3) -> tuple[float, float]:
    """(last stable, first unstable) sample times, 0.1 ms apart."""
    hi = lo
    while stable(hi, truth):
        lo, hi = hi, hi * 1.5
    while hi - lo > 1e-4:
        mid = round((lo + hi) / 2, 5)
        lo, hi = (mid, hi) if stable(mid, truth) else (lo, mid)
    return lo, hi


def main() -> None:
    truth = reference.solve(10.0, rtol=1e-11, atol=1e-13)
    gaps = [gap(ts, truth)[0] for ts in SAMPLE_TIMES]
    for ts, g in zip(SAMPLE_TIMES, gaps, strict=True):
        print(f"Ts = {ts * 1e3:5.2f} ms: max |x_sampled - x_continuous| = {g:.3e} m")
    slopes = np.diff(np.log(gaps)) / np.diff(np.log(SAMPLE_TIMES))
    print("local orders:", " ".join(f"{s:.2f}" for s in slopes))
    last, first = stability_limit(truth)
    print(f"stable up to Ts = {last * 1e3:.2f} ms; lost at {first * 1e3:.2f} ms")

    fig = Figure(figsize=(7.0, 4.5), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ms = np.array(SAMPLE_TIMES) * 1e3
    ax.loglog(ms, gaps, "o-", label="max |x_sampled − x_continuous| over 10 s")
    ax.loglog(ms, gaps[2] * ms / ms[2], "k--", lw=0.8, label="first order (∝ Ts)")
    ax.axvline(first * 1e3, color="r", lw=0.8, label=f"loop lost at Ts = {first * 1e3:.1f} ms")
    ax.set_xlim(0.2, first * 1e3 * 1.3)
    ax.set_xlabel("sample time Ts (ms)")
    ax.set_ylabel("distance (m)")
    ax.set_title("The sampled Figure 1 against the continuous loop")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    write_atomic(OUT, buffer.getvalue())


if __name__ == "__main__":
    main()
