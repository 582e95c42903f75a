"""The figure of a linearized loop: its poles in the z plane (and a zoom) and as equivalent s."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from blocks.analysis.figures import square_up, unit_circle, xy, zoom_on
from blocks.analysis.loop_linearization import LoopLinearization
from blocks.analysis.modes import format_complex


def loop_poles_figure(lin: LoopLinearization, title: str | None = None) -> Figure:
    """The closed-loop poles: z plane with the unit circle, a zoom, and the equivalent s.

    Poles with |z| ≥ 1 are red, and their equivalent s is written next to them.
    """
    fig = Figure(figsize=(15, 4.8), layout="constrained")
    z_ax, zoom_ax, s_ax = fig.subplots(1, 3)
    modes = lin.modes()
    inside = [m for m in modes if abs(m.pole) < 1.0]
    outside = [m for m in modes if abs(m.pole) >= 1.0]
    for ax in (z_ax, zoom_ax):
        unit_circle(ax)
        ax.plot(*xy([m.pole for m in inside]), "x", color="C0", ms=9, mew=2, label="|z| < 1")
        if outside:
            ax.plot(
                *xy([m.pole for m in outside]),
                "x",
                color="C3",
                ms=11,
                mew=2.5,
                label="|z| ≥ 1 (unstable)",
            )
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
    z_ax.set_title("z plane", fontsize=10)
    z_ax.legend(fontsize=8, loc="lower left")
    zoom_on(zoom_ax, [m.pole for m in modes])
    zoom_ax.set_title("z plane, close to the poles", fontsize=10)
    finite_in = [m.s for m in inside if np.isfinite(m.s.real)]
    s_ax.plot(*xy(finite_in), "x", color="C0", ms=9, mew=2)
    if outside:
        s_ax.plot(*xy([m.s for m in outside]), "x", color="C3", ms=11, mew=2.5)
        for m in outside:
            s_ax.annotate(
                f"s = {format_complex(m.s, 4)} 1/s",
                (m.s.real, m.s.imag),
                textcoords="offset points",
                xytext=(-75, 10),
                color="C3",
                fontsize=9,
            )
    s_ax.axvline(0, color="0.5", lw=0.6)
    s_ax.axhline(0, color="0.5", lw=0.6)
    square_up(s_ax, [m.s for m in modes if np.isfinite(m.s.real)])
    s_ax.set_xlabel("Re s = Re ln(z)/T (1/s)")
    s_ax.set_ylabel("Im s (rad/s)")
    s_ax.set_title(f"equivalent s = ln(z)/T, T = {lin.dt:g} s", fontsize=10)
    s_ax.grid(True, alpha=0.3)
    fig.suptitle(
        title or f"Closed-loop poles at t = {lin.time:g} s ({len(modes)} states)", fontsize=11
    )
    return fig
