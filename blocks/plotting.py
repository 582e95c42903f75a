"""Figures of a run, drawn from the plot spec a diagram file gives (its ``plots`` section).

The spec is the resolved one that :mod:`blocks.diagram_file.plots` produces and
that ``metadata.json`` keeps, so that a saved run can be redrawn without the
diagram. Figures are drawn with matplotlib's Agg canvas (no display, no global
pyplot state) and written as PNG files, atomically.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from blocks.engine.results import Results, write_atomic
from blocks.errors import BlocksError

#: Pixels per inch of the PNG files.
DPI = 120


class PlotError(BlocksError, ValueError):
    """A plot names a signal that the results do not hold."""


def draw_plots(
    results: Results, plots: Sequence[dict[str, Any]], directory: str | os.PathLike[str]
) -> list[Path]:
    """Draw every plot of ``plots`` from ``results`` into ``directory``; the PNG paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    return [draw_plot(results, plot, out / f"{plot['file']}.png") for plot in plots]


def draw_plot(results: Results, plot: dict[str, Any], path: Path) -> Path:
    """One figure: its axes stacked, sharing the time axis."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    axes_specs = plot["axes"]
    figure = Figure(figsize=(8.0, 2.2 + 2.3 * len(axes_specs)), dpi=DPI)
    FigureCanvasAgg(figure)
    grid = figure.subplots(len(axes_specs), 1, squeeze=False, sharex=_all_time(axes_specs))
    for ax, spec in zip(grid[:, 0], axes_specs, strict=True):
        _draw_axes(ax, results, spec)
    if len(axes_specs) > 1 and _all_time(axes_specs):
        for ax in grid[:-1, 0]:
            ax.set_xlabel("")
    figure.suptitle(plot.get("title", ""))
    status = results.status
    if status != "completed":
        figure.text(0.01, 0.01, f"run {status}", color="red", fontsize=9)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return write_atomic(path, buffer.getvalue())


def _all_time(axes_specs: Sequence[dict[str, Any]]) -> bool:
    return all(spec.get("x") is None for spec in axes_specs)


def _draw_axes(ax: Any, results: Results, spec: dict[str, Any]) -> None:
    x_spec = spec.get("x")
    for signal in spec["signals"]:
        for label, (x, y) in _curves(results, signal, x_spec):
            ax.plot(x, y, label=label, linewidth=1.3)
    for line in spec.get("hlines", []):
        ax.axhline(
            line["value"], color="0.35", linestyle="--", linewidth=1.0, label=line.get("label")
        )
    ax.set_title(spec.get("title", ""), fontsize=10)
    ax.set_xlabel(spec.get("xlabel") or ("time (s)" if x_spec is None else _name(x_spec)))
    ax.set_ylabel(spec.get("ylabel", ""))
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")


def _curves(results: Results, signal: dict[str, Any], x_spec: dict[str, Any] | None):
    """``(label, (x, y))`` for each component (and member) the signal spec selects."""
    values = _values(results, signal["name"])
    times = results.times.get(signal["name"], results.t)
    if x_spec is not None:
        x_values = _values(results, x_spec["name"])
        xs = x_values[..., x_spec["component"] or 0]
    else:
        xs = None
    components = (
        [signal["component"]] if signal["component"] is not None else range(values.shape[-1])
    )
    explicit = signal.get("label")
    for c in components:
        if explicit:
            label = explicit if len(components) == 1 else f"{explicit}[{c}]"
        else:
            label = signal["name"] if values.shape[-1] == 1 else f"{signal['name']}[{c}]"
        if results.members is None:
            yield label, (times if xs is None else xs, values[:, c])
        else:
            for m in range(values.shape[0]):
                x = times if xs is None else xs[m]
                yield f"{label}, member {m}", (x, values[m, :, c])


def _values(results: Results, name: str) -> np.ndarray:
    if name not in results:
        known = ", ".join(results.signals) or "(none)"
        raise PlotError(f"the plot needs {name!r}, which was not recorded (recorded: {known})")
    return np.asarray(results[name])


def _name(spec: dict[str, Any]) -> str:
    c = spec.get("component")
    return spec["name"] if c is None else f"{spec['name']}[{c}]"
