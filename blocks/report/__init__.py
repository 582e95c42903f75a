"""A page to look at a run: one self-contained HTML file of a results folder.

``blocks report RESULTS_DIR`` (or :func:`write_report`) writes
``RESULTS_DIR/report.html``: the drawing of the diagram, where a click on a block
or a wire plots its recorded signals (plotly.js, embedded: zoom, pan, hover
values), every recorded signal as a button, the run's figures (its plots and
any analysis figures given), and its metadata. The page needs no server and
loads nothing from the network, so it can be mailed or archived as it is.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from blocks.report.content import MAX_POINTS, ReportContent, read_content
from blocks.report.page import PlotlyMissingError, render_page

#: The report's file name inside a results folder (a run replaces it with the folder).
REPORT_FILE = "report.html"

__all__ = [
    "MAX_POINTS",
    "REPORT_FILE",
    "PlotlyMissingError",
    "ReportContent",
    "report_html",
    "write_report",
]


def report_html(
    results_dir: str | os.PathLike[str],
    *,
    extra_figures: Iterable[str | os.PathLike[str]] = (),
    max_points: int = MAX_POINTS,
) -> str:
    """The report page of the results folder ``results_dir``, as text.

    ``extra_figures`` are more PNG files, or folders of them (``blocks analyze --out``'s),
    shown beside the run's own plots; ``max_points`` caps the rows kept per signal.
    """
    folder = Path(results_dir)
    content = read_content(folder, extra_figures=[Path(p) for p in extra_figures])
    return render_page(content, folder, max_points=max_points)


def write_report(
    results_dir: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    extra_figures: Iterable[str | os.PathLike[str]] = (),
    max_points: int = MAX_POINTS,
) -> Path:
    """Write the report of ``results_dir`` to ``out`` (default ``results_dir/report.html``).

    The file is written whole through a temporary file and a rename: a reader sees the old
    report or the new one. Returns the path written.
    """
    from blocks.engine.results import write_atomic

    target = Path(out) if out is not None else Path(results_dir) / REPORT_FILE
    page = report_html(results_dir, extra_figures=extra_figures, max_points=max_points)
    return write_atomic(target, page.encode("utf-8"))
