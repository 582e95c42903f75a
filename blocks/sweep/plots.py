"""Figures of a sweep: a metric over one swept parameter, or a heat map over two.

Drawn from the store's Dataset (:meth:`blocks.sweep.store.SweepStore.dataset`)
reshaped to its grid (:func:`blocks.sweep.store.to_grid`):

* one grid dimension: the metric as a line against it; with a ``sample``
  dimension (random or quasi-random parameters) the line is the median over
  the samples and the band their 5-95 % range;
* two grid dimensions: a heat map, the first along x and the second along y
  (more are reduced by taking the median over the others' values, and the
  figure says so);
* members that failed (an error, or a metric that is not finite) are marked:
  a grey cross on the heat map, a red tick on the line plot, counted in the title.

A dimension whose values are a geometric progression (a ``logspace``) gets a
log axis. Figures use matplotlib's Agg canvas: no display, no pyplot state.
"""

from __future__ import annotations

import io
import os
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from blocks.engine.results import write_atomic
from blocks.errors import BlocksError

#: Pixels per inch of the PNG files.
DPI = 120


class SweepPlotError(BlocksError, ValueError):
    """A sweep figure that cannot be drawn (no grid dimension, an unknown metric)."""


def draw_sweep_plots(dataset: Any, folder: str | os.PathLike[str]) -> list[Path]:
    """One PNG per metric of the sweep's Dataset, ``<metric>.png`` in ``folder``; their paths."""
    from blocks.sweep.store import to_grid

    grid = to_grid(dataset)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    return [
        write_atomic(out / f"{name}.png", render_metric(grid, name)) for name in _metrics(dataset)
    ]


def render_metric(grid: Any, metric: str) -> bytes:
    """The figure of ``metric`` over the grid Dataset ``grid`` (see the module doc), as PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if metric not in grid:
        raise SweepPlotError(f"the sweep has no metric {metric!r}: {', '.join(_metrics(grid))}")
    values = grid[metric]
    dims = [d for d in values.dims if d != "sample"]
    if not dims:
        raise SweepPlotError("the sweep has no grid dimension to draw the metric along")
    failed = _failed(grid, metric)
    figure = Figure(figsize=(7.5, 5.0), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    ax = figure.subplots()
    expression = grid.attrs.get("metrics", {}).get(metric, "") if hasattr(grid, "attrs") else ""
    if len(dims) == 1:
        _line(ax, values, failed, dims[0])
        reduced = ""
    else:
        reduced = _heat_map(ax, figure, values, failed, dims)
    count = int(failed.sum()) if failed.size else 0
    title = "\n".join(textwrap.wrap(f"{metric} = {expression}" if expression else metric, 80))
    if count:
        title += f"\n{count} of {failed.size} members failed"
    if reduced:
        title += f"\n({reduced})"
    ax.set_title(title, fontsize=10)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _metrics(dataset: Any) -> list[str]:
    meta = dataset.attrs.get("metrics", {})
    return [name for name in meta if name in dataset]


def _failed(grid: Any, metric: str) -> np.ndarray:
    """Where a member failed: it has an error text, or the metric is not finite."""
    bad = ~np.isfinite(np.asarray(grid[metric], dtype=float))
    if "error" in grid:
        bad |= np.asarray(grid["error"].astype(str) != "")
    if "done" in grid:
        bad &= np.asarray(grid["done"], dtype=bool)  # not computed yet is not failed
    return bad


def _is_log(coords: np.ndarray) -> bool:
    c = np.asarray(coords, dtype=float)
    if len(c) < 3 or np.any(c <= 0):
        return False
    ratios = c[1:] / c[:-1]
    return bool(np.allclose(ratios, ratios[0], rtol=1e-6) and not np.isclose(ratios[0], 1.0))


def _line(ax: Any, values: Any, failed: np.ndarray, dim: str) -> None:
    x = np.asarray(values[dim], dtype=float)
    y = np.asarray(values, dtype=float)
    if "sample" in values.dims:
        axis = values.dims.index("sample")
        middle = np.nanmedian(y, axis=axis)
        low, high = np.nanpercentile(y, [5, 95], axis=axis)
        ax.fill_between(x, low, high, alpha=0.25, label="5-95 % of the samples")
        ax.plot(x, middle, marker="o", markersize=3, label="median")
        bad = failed.any(axis=axis)
    else:
        ax.plot(x, y, marker="o", markersize=3, label=values.name)
        bad = failed
    if bad.any():
        ax.plot(x[bad], np.zeros(int(bad.sum())), "|", color="red", markersize=14,
                label="failed")  # fmt: skip
    if _is_log(x):
        ax.set_xscale("log")
    ax.set_xlabel(dim)
    ax.set_ylabel(str(values.name))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def _heat_map(ax: Any, figure: Any, values: Any, failed: np.ndarray, dims: list[str]) -> str:
    x_dim, y_dim = dims[0], dims[1]
    others = [d for d in values.dims if d not in (x_dim, y_dim)]
    data = values.transpose(y_dim, x_dim, *others)
    bad = np.asarray(
        type(values)(failed, dims=values.dims).transpose(y_dim, x_dim, *others), dtype=bool
    )
    z = np.asarray(data, dtype=float)
    if others:
        flat = z.reshape(z.shape[0], z.shape[1], -1)
        z = np.nanmedian(flat, axis=2)
        bad = bad.reshape(bad.shape[0], bad.shape[1], -1).any(axis=2)
    x = np.asarray(values[x_dim], dtype=float)
    y = np.asarray(values[y_dim], dtype=float)
    mesh = ax.pcolormesh(_edges(x, _is_log(x)), _edges(y, _is_log(y)), np.ma.masked_invalid(z),
                         shading="flat", cmap="viridis")  # fmt: skip
    figure.colorbar(mesh, ax=ax, label=str(values.name))
    if bad.any():
        yy, xx = np.nonzero(bad)
        ax.plot(x[xx], y[yy], "x", color="0.5", markersize=7, label="failed")
        ax.legend(fontsize=8, loc="upper right")
    if _is_log(x):
        ax.set_xscale("log")
    if _is_log(y):
        ax.set_yscale("log")
    ax.set_xlabel(x_dim)
    ax.set_ylabel(y_dim)
    return f"median over {', '.join(others)}" if others else ""


def _edges(centres: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around grid points (midpoints; in log space on a log axis)."""
    c = np.log10(centres) if log else centres.astype(float)
    if len(c) == 1:
        step = abs(c[0]) * 0.1 or 0.5
        edges = np.array([c[0] - step, c[0] + step])
    else:
        middle = (c[1:] + c[:-1]) / 2
        edges = np.concatenate(
            [[c[0] - (middle[0] - c[0])], middle, [c[-1] + (c[-1] - middle[-1])]]
        )
    return 10.0**edges if log else edges
