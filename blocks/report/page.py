"""The report as one HTML document: the template of ``assets/`` filled with a run's content.

Every text that comes from the results folder (names, parameters, errors, the
metadata) is HTML-escaped; the signals travel as JSON inside a
``<script type="application/json">`` element with ``<`` escaped, so no text of
a folder can end that element. The page's Content-Security-Policy
(:func:`content_security_policy`) is a second wall behind the escaping: it lets
the page load nothing (no network, no other file), run no script but its own two
(each allowed by its SHA-256 hash, so an inline script or event handler that got
in would not run), submit no form and change no base address.
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
import re
from html import escape
from importlib import resources
from importlib.util import find_spec
from pathlib import Path
from string import Template
from typing import Any

from blocks.report.content import ReportContent, signals_payload

#: Metadata shown in the run table, in order, with their labels (the rest is in the JSON).
_RUN_ROWS = (
    ("diagram", "diagram"),
    ("status", "status"),
    ("duration", "duration (s)"),
    ("base_step", "base step (s)"),
    ("wall_time_s", "wall time (s)"),
    ("members", "members"),
    ("diagram_file", "diagram file"),
    ("diagram_sha256", "diagram fingerprint"),
)


class PlotlyMissingError(RuntimeError):
    """plotly (whose plotly.js the page embeds) is not installed."""


def content_security_policy(scripts: list[str]) -> str:
    """The page's policy, with the SHA-256 of each script it runs (the text between the tags).

    Styles stay inline-allowed: plotly.js adds its style rules at run time; a style can
    fetch nothing, since nothing may be loaded. ``frame-ancestors`` and ``sandbox`` cannot
    be given in a page's own ``<meta>`` (browsers ignore them there), so they are not.
    """
    hashes = " ".join(f"'sha256-{_sha256(text)}'" for text in scripts)
    return (
        f"default-src 'none'; script-src {hashes}; script-src-attr 'none'; "
        "style-src 'unsafe-inline'; img-src data:; form-action 'none'; base-uri 'none'"
    )


def _sha256(text: str) -> str:
    return base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii")


def script_text(text: str) -> str:
    """``text`` as it may stand between ``<script>`` tags and hash as the browser hashes it:
    no ``</script`` in it, and line ends as the HTML parser leaves them (LF)."""
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    return re.sub(r"</(script)", r"<\\/\1", text, flags=re.IGNORECASE)


def plotly_js() -> str:
    """The minified plotly.js that the ``plotly`` package ships, read without importing it."""
    spec = find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        raise PlotlyMissingError("the report embeds plotly.js: pip install plotly")
    path = Path(next(iter(spec.submodule_search_locations))) / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise PlotlyMissingError(f"plotly.js is missing from the plotly package ({path})")
    return script_text(path.read_text(encoding="utf-8"))


def _asset(name: str) -> str:
    return resources.files("blocks.report").joinpath("assets", name).read_text(encoding="utf-8")


def render_page(content: ReportContent, folder: Path, *, max_points: int) -> str:
    """The whole HTML document of ``content`` (read from ``folder``)."""
    from blocks import __version__
    from blocks.plotting import stop_text

    results = content.results
    data: dict[str, Any] = signals_payload(results, max_points)
    data["views"] = {view.path: view.data for view in content.views}
    status = results.status
    if status != "completed" and len(results.t):
        data["stop"] = {"t": float(results.t[-1]), "text": stop_text(results)}
    span = f"{results.t[-1]:g} s simulated, {len(results.t)} rows" if len(results.t) else "no rows"
    status_line = (
        f"Completed: {span}, {len(results.signals)} signals."
        if status == "completed"
        else f"{stop_text(results)} ({span}, {len(results.signals)} signals)."
    )
    plotly, script = plotly_js(), script_text(_asset("report.js"))
    return Template(_asset("report.html")).substitute(
        csp=escape(content_security_policy([plotly, script]), quote=False),
        version=escape(__version__),
        title=escape(content.title),
        status_class=status if status in ("completed", "failed", "interrupted") else "other",
        status_line=escape(status_line),
        notes="".join(f'<p class="note">{escape(n)}</p>' for n in content.notes),
        drawing_hint=escape(_drawing_hint(content)),
        drawing_note=escape(content.drawing_note),
        svg=content.svg or "",
        inside_views="".join(
            f'<template data-view="{escape(v.path)}">{v.svg}</template>' for v in content.views[1:]
        ),
        signal_buttons=_signal_buttons(data["signals"]),
        plot_hint=escape(
            "Nothing was recorded in this run." if not results.signals else "No signal chosen yet."
        ),
        figures=_figures(content),
        run_table=_run_table(results.metadata, status),
        parameters_table=_parameters_table(results.metadata),
        metadata_json=escape(json.dumps(results.metadata, indent=2, default=str)),
        folder=escape(str(folder)),
        data=json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c"),
        css=_asset("report.css"),
        plotly=plotly,
        script=script,
    )


def _drawing_hint(content: ReportContent) -> str:
    """What the drawing does on a click."""
    hint = "Click a block or a wire to plot its recorded signals."
    if content.views and "subsystem" in content.views[0].data["boxes"].values():
        hint += (
            " A framed box is a subsystem: a click on it opens its inside; the path above "
            "the drawing (or the browser's Back) leads out again."
        )
    return hint


def _signal_buttons(signals: dict[str, Any]) -> str:
    buttons = []
    for name, s in signals.items():
        unit = f" {s['unit']}" if s["unit"] else ""
        text = f"{name} [{s['width']}]{unit}"
        buttons.append(
            f'<button type="button" data-signal="{escape(name)}">{escape(text)}</button>'
        )
    return "".join(buttons)


def _figures(content: ReportContent) -> str:
    if not content.figures:
        return ""
    items = []
    for figure in content.figures:
        src = "data:image/png;base64," + base64.b64encode(figure.png).decode("ascii")
        items.append(
            f'<figure><img alt="{escape(figure.name)}" src="{src}">'
            f"<figcaption>{escape(figure.name)}</figcaption></figure>"
        )
    return '<section id="figures">\n<h2>Figures</h2>\n' + "\n".join(items) + "\n</section>"


def _run_table(metadata: dict[str, Any], status: str) -> str:
    rows = []
    for key, label in _RUN_ROWS:
        value = status if key == "status" else metadata.get(key)
        if value is None or value == "":
            continue
        rows.append(f"<tr><th>{escape(label)}</th><td>{escape(_text(value))}</td></tr>")
    error = metadata.get("error")
    if error:
        rows.append(f"<tr><th>error</th><td><pre>{escape(str(error))}</pre></td></tr>")
    versions = metadata.get("versions")
    if isinstance(versions, dict) and versions:
        text = ", ".join(f"{k} {v}" for k, v in versions.items())
        rows.append(f"<tr><th>versions</th><td>{escape(text)}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def _parameters_table(metadata: dict[str, Any]) -> str:
    parameters = metadata.get("parameters")
    overrides = metadata.get("overrides")
    overridden = set(overrides) if isinstance(overrides, dict) else set()
    if not isinstance(parameters, dict) or not parameters:
        return ""
    rows = [
        f'<tr><th>{escape(str(k))}</th><td class="number">{escape(_text(v))}</td>'
        f"<td>{'set for this run' if k in overridden else ''}</td></tr>"
        for k, v in parameters.items()
    ]
    return "<h3>Parameters</h3><table>" + "".join(rows) + "</table>"


def _text(value: Any) -> str:
    """A metadata value as a short text: numbers with 6 significant digits."""
    if isinstance(value, float) and math.isfinite(value):
        return f"{value:.6g}"
    if isinstance(value, (dict, list)):
        return json.dumps(value, default=str)[:500]
    return str(value)
