"""Drawing helpers shared by the analysis figures, and the atomic PNG writer.

Figures are built as ``matplotlib.figure.Figure`` objects directly (no pyplot
state), so they work without a display and inside other programs.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator


def save_figure(fig: Figure, path: str | os.PathLike) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically, as results are written.

    Rendered in memory, then written through a temporary file and a rename
    (:func:`~blocks.engine.results.write_atomic`), with the mode the umask gives.
    """
    from blocks.engine.results import write_atomic

    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    png = io.BytesIO()
    fig.savefig(png, dpi=110, format="png")
    return write_atomic(target, png.getvalue())


def xy(values) -> tuple[np.ndarray, np.ndarray]:
    arr = np.asarray(list(values), dtype=complex)
    return arr.real, arr.imag


def zoom_on(ax, points) -> None:
    """Frame ``points`` with a margin (the unit circle and the rest stay drawn around)."""
    arr = np.asarray(list(points), dtype=complex)
    if arr.size == 0:
        return
    lo_x, hi_x, lo_y, hi_y = arr.real.min(), arr.real.max(), arr.imag.min(), arr.imag.max()
    half = max(hi_x - lo_x, hi_y - lo_y, 1e-3 * max(1.0, np.abs(arr).max())) * 0.75
    cx, cy = (lo_x + hi_x) / 2, (lo_y + hi_y) / 2
    ax.set_aspect("auto")
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.ticklabel_format(useOffset=False)
    ax.xaxis.set_major_locator(MaxNLocator(4))
    ax.yaxis.set_major_locator(MaxNLocator(5))


def square_up(ax, points) -> None:
    """An imaginary axis at least a quarter of the real extent, so that a round-off split
    of a double pole (Im s ~ 1e-6) does not fill the plot as if it were a resonance."""
    arr = np.asarray(list(points), dtype=complex)
    if arr.size == 0:
        return
    extent = max(float(np.ptp(arr.real)), float(np.max(np.abs(arr.real))), 1e-3)
    half = max(1.15 * float(np.max(np.abs(arr.imag))), 0.25 * extent)
    ax.set_ylim(-half, half)


def unit_circle(ax) -> None:
    theta = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(theta), np.sin(theta), color="0.5", lw=0.8)
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
