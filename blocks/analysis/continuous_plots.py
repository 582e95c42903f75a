"""The figure of a linearized continuous loop: its poles in the s plane, and the slow ones."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from blocks.analysis.continuous_loop import ContinuousLinearization
from blocks.analysis.figures import square_up, xy, zoom_on
from blocks.analysis.modes import format_complex


def continuous_poles_figure(lin: ContinuousLinearization, title: str | None = None) -> Figure:
    """The closed-loop poles s (1/s): all of them, and a zoom on the slower half.

    Poles with Re s ≥ 0 are red, their value written beside them.
    """
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    all_ax, zoom_ax = fig.subplots(1, 2)
    modes = lin.modes()
    stable = [m.pole for m in modes if m.s.real < 0.0]
    unstable = [m.pole for m in modes if m.s.real >= 0.0]
    for ax in (all_ax, zoom_ax):
        ax.plot(*xy(stable), "x", color="C0", ms=9, mew=2, label="Re s < 0")
        if unstable:
            ax.plot(*xy(unstable), "x", color="C3", ms=11, mew=2.5, label="Re s ≥ 0 (unstable)")
            for s in unstable:
                ax.annotate(
                    f"s = {format_complex(s, 4)} 1/s",
                    (s.real, s.imag),
                    textcoords="offset points",
                    xytext=(-75, 10),
                    color="C3",
                    fontsize=9,
                )
        ax.axvline(0, color="0.5", lw=0.6)
        ax.axhline(0, color="0.5", lw=0.6)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("Re s (1/s)")
        ax.set_ylabel("Im s (rad/s)")
    poles = [m.pole for m in modes]
    square_up(all_ax, poles)
    all_ax.set_title("s plane", fontsize=10)
    all_ax.legend(fontsize=8, loc="lower left")
    if poles:
        frequencies = np.array([m.natural_frequency for m in modes])
        slow = [p for p, w in zip(poles, frequencies, strict=True) if w <= np.median(frequencies)]
        zoom_on(zoom_ax, slow)
    zoom_ax.set_title("s plane, the slower half of the poles", fontsize=10)
    fig.suptitle(
        title
        or f"Closed-loop poles of the continuous loop at t = {lin.time:g} s ({len(modes)} states)",
        fontsize=11,
    )
    return fig
