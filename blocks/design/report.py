"""What ``blocks tune`` and ``blocks fit`` write beside the new diagram file: a summary, the
history of the search, and the figures before and after.

* ``report.json``: the parameters (start, result, bounds; for a fit the standard
  errors and confidence intervals), the cost before and after, the constraints,
  the message, the runs and the CPU time;
* ``history.csv``: one row per iteration (tune) or run (fit): its cost and values;
* ``cost.png``: the cost over the iterations;
* ``before_after.png``: each signal the cost and constraints read (tune), or each
  fitted signal with its data (fit), at the start and at the result.

Every file is written whole or not at all (``write_atomic``).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from blocks.design.sensitivity import SensitivityResults
from blocks.engine.results import write_atomic

DPI = 110


def write_summary(
    folder: Path,
    command: str,
    names: Sequence[str],
    history: Sequence[dict[str, Any]],
    fields: dict[str, Any],
    *,
    runs: int,
    cpu: float,
    not_written: Sequence[str],
) -> None:
    """``report.json`` (``fields`` and what every command says: its runs, CPU seconds, the
    ``--set`` options not written into the new diagram, the history) and ``history.csv``."""
    data = {"command": command, **fields, "runs": runs, "cpu_s": cpu}
    data |= {"not_written": list(not_written), "history": list(history)}
    write_json(folder, data)
    write_history(folder, history, names)


def write_json(folder: Path, data: dict[str, Any]) -> Path:
    """``report.json`` (NaN and infinities written as null)."""
    text = json.dumps(_jsonable(data), indent=2, allow_nan=False)
    return write_atomic(folder / "report.json", (text + "\n").encode())


def write_history(folder: Path, rows: Sequence[dict[str, Any]], names: Sequence[str]) -> Path:
    """``history.csv``: the step (iteration or run), the cost, the violation if any, the values."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    step = "iteration" if rows and "iteration" in rows[0] else "run"
    extra = ["violation"] if rows and "violation" in rows[0] else []
    writer.writerow([step, "cost", *extra, *names])
    for row in rows:
        writer.writerow(
            [
                row[step],
                repr(row["cost"]),
                *(repr(row[e]) for e in extra),
                *(repr(row["values"][n]) for n in names),
            ]
        )
    return write_atomic(folder / "history.csv", buffer.getvalue().encode())


def cost_figure(folder: Path, rows: Sequence[dict[str, Any]], title: str) -> Path:
    """``cost.png``: the cost of each iteration or run."""
    figure, ax = _figure(1)
    step = "iteration" if rows and "iteration" in rows[0] else "run"
    x = [r[step] for r in rows]
    y = [r["cost"] for r in rows]
    ax[0].plot(x, y, "o-")
    if all(v > 0 for v in y):
        ax[0].set_yscale("log")
    ax[0].set_xlabel(step)
    ax[0].set_ylabel("cost")
    ax[0].set_title(title)
    ax[0].grid(True, alpha=0.3)
    return _write(folder / "cost.png", figure)


def before_after_figure(
    folder: Path,
    components: Sequence[tuple[str, int]],
    before: SensitivityResults,
    after: SensitivityResults,
    title: str,
    data: Sequence[tuple[np.ndarray, np.ndarray] | None] = (),
) -> Path:
    """``before_after.png``: each ``(signal, component)`` at the start and at the result, with
    its measured data where given."""
    figure, axes = _figure(len(components))
    for i, (ax, (signal, component)) in enumerate(zip(axes, components, strict=True)):
        measured = data[i] if i < len(data) else None
        if measured is not None:
            ax.plot(*measured, ".", color="0.6", markersize=2, label="measured")
        t0, t1 = before.results.times[signal], after.results.times[signal]
        ax.plot(t0, before[signal][:, component], "--", label="start")
        ax.plot(t1, after[signal][:, component], "-", label="result")
        ax.set_ylabel(f"{signal}[{component}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title)
    return _write(folder / "before_after.png", figure)


def _figure(rows: int) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8.0, 1.2 + 2.3 * max(1, rows)), dpi=DPI)
    FigureCanvasAgg(figure)
    axes = figure.subplots(max(1, rows), 1, squeeze=False, sharex=True)[:, 0]
    return figure, axes


def _write(path: Path, figure: Any) -> Path:
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return write_atomic(path, buffer.getvalue())


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if np.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    return value
