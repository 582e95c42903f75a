"""Draw the figures of docs/theory.md: ``python -m tests.figure1.figures``.

Figures 3, 4 and 5 of the paper are drawn from the plot spec of
``diagrams/figure1.yaml`` (what ``blocks run`` draws), and two of our own:
the run with the paper's literal sign of F, and the Lyapunov function.
"""

from __future__ import annotations

import io
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from blocks.diagram_file import load_diagram
from blocks.engine.results import write_atomic
from blocks.engine.simulator import Simulator
from blocks.errors import SimulationError
from blocks.plotting import draw_plot
from tests.figure1.build import SCENARIO, figure1
from tests.figure1.test_closed_loop import FIGURE1, lyapunov

OUT = Path(__file__).parents[2] / "docs" / "figures"


def _save(figure: Figure, path: Path) -> None:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    write_atomic(path, buffer.getvalue())


def main() -> None:
    file = load_diagram(FIGURE1)
    run = Simulator(file.diagram, base_step=file.base_step).run(file.duration)
    names = {"figure3_trajectories": "theory-figure3.png",
             "figure4_impedance_errors": "theory-figure4.png",
             "figure5_estimated_parameters": "theory-figure5.png"}  # fmt: skip
    for plot in file.plots:
        draw_plot(run, plot, OUT / names[plot["file"]])

    try:
        Simulator(figure1(force_sign="literal")).run(10.0)
        raise RuntimeError("the literal-sign run was expected to fail")
    except SimulationError as exc:
        literal, stop = exc.results, exc.time
    fig = Figure(figsize=(8.0, 6.0), dpi=120)
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for res, label, style in ((run, "F on the robot (ours)", "-"),
                              (literal, "paper's literal sign", "--")):  # fmt: skip
        keep = (res.t >= 4.8) & (res.t <= 5.6)
        ax1.plot(res.t[keep], res["arm.x"][keep, 0], style, label=label)
        ax2.plot(res.t[keep], res["arm.F"][keep, 0], style, label=label)
    ax1.axhline(SCENARIO["x1e"], color="k", lw=0.8, label="wall")
    ax1.axvline(stop, color="r", lw=0.8, label=f"singular at t = {stop:.3f} s")
    ax1.set_ylabel("x1 (m)")
    ax1.set_ylim(0.55, 2.05)
    ax1.legend(loc="upper left", fontsize=8)
    ax1.set_title("Contact with the paper's literal sign of F: the arm pushes itself in")
    ax2.set_ylabel("F1 (N)")
    ax2.set_ylim(-400, 50)
    ax2.set_xlabel("t (s)")
    ax2.grid(alpha=0.3)
    ax1.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, OUT / "theory-literal-sign.png")

    V = lyapunov(run["arm.q"], run["lambda_filter.v"], run["controller.theta_hat"])
    fig = Figure(figsize=(8.0, 3.5), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.semilogy(run.t, V)
    ax.axvline(5.05, color="k", lw=0.8, label="first contact")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("V (J)")
    ax.set_title("V = ½(θ̃ᵀΓ⁻¹θ̃ + vᵀHv) along the 1 ms run")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    _save(fig, OUT / "theory-lyapunov.png")
    print("wrote", ", ".join(sorted(p.name for p in OUT.glob("theory-*.png"))))


if __name__ == "__main__":
    main()
