"""The ``plots`` section, resolved to a plain spec that is saved with the results.

The resolved spec has only numbers and strings (reference lines evaluated,
signals split into name and component), so that ``blocks plot RESULTS`` can
redraw the figures from ``metadata.json`` without the diagram file::

    {"title": ..., "file": ..., "axes": [{"title", "signals": [{"name", "component",
     "label"}], "x": {...} | None, "xlabel", "ylabel", "hlines": [{"value", "label"}],
     "markers": [{"signal": {...}, "value", "label"}]}]}

A marker is a vertical line where a signal first reaches a value (the wall's
contact, ``{signal: "arm.x[0]", reaches: x1e, label: contact}``).
"""

from __future__ import annotations

import math
import re
from typing import Any

from blocks.diagram_file.problems import Problems
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.engine.scoped_names import split_signal

_AXES_KEYS = ("title", "signals", "x", "labels", "xlabel", "ylabel", "hlines", "markers")


def plotted_signals(plots: list[dict[str, Any]]) -> list[tuple[str, tuple]]:
    """Every ``block.port`` a plot draws, with its path in the file (they are recorded)."""
    found = []
    for i, plot in enumerate(plots):
        for axes, base in _axes_of(plot, ("plots", i)):
            for k, text in enumerate(axes.get("signals", [])):
                found.append((_split(text)[0], (*base, "signals", k)))
            if "x" in axes:
                found.append((_split(axes["x"])[0], (*base, "x")))
            for k, marker in enumerate(axes.get("markers", [])):
                if isinstance(marker, dict) and isinstance(marker.get("signal"), str):
                    found.append((_split(marker["signal"])[0], (*base, "markers", k, "signal")))
    return found


def _axes_of(plot: dict[str, Any], path: tuple) -> list[tuple[dict[str, Any], tuple]]:
    """Each axes spec of a plot with its path (a plot without ``axes`` is one axes)."""
    if "axes" in plot:
        return [(a, (*path, "axes", j)) for j, a in enumerate(plot["axes"])]
    return [({k: v for k, v in plot.items() if k in _AXES_KEYS and k != "title"}, path)]


def _split(text: str) -> tuple[str, int | None]:
    found = split_signal(text)
    if found is None:  # the schema has refused it already
        return text.strip(), None
    block, port, index = found
    return f"{block}.{port}", index


def resolve_plots(
    plots: list[dict[str, Any]],
    widths: dict[str, int],
    reader: Reader,
    problems: Problems,
) -> list[dict[str, Any]]:
    """The plain spec of each plot; ``widths`` gives the recorded signals' widths."""
    resolved = []
    used_files: set[str] = set()
    for i, plot in enumerate(plots):
        title = plot.get("title", f"Plot {i + 1}")
        file = plot.get("file") or _file_name(title, i)
        if file in used_files:
            problems.add(f"two plots write {file}.png; give one a `file`", ("plots", i))
        used_files.add(file)
        axes = []
        for spec, base in _axes_of(plot, ("plots", i)):
            axes.append(_resolve_axes(spec, base, widths, reader, problems))
        resolved.append({"title": title, "file": file, "axes": axes})
    return resolved


def _resolve_axes(
    spec: dict[str, Any], base: tuple, widths: dict[str, int], reader: Reader, problems: Problems
) -> dict[str, Any]:
    signals = []
    labels = spec.get("labels")
    for k, text in enumerate(spec.get("signals", [])):
        signals.append(_signal(text, (*base, "signals", k), widths, problems))
    if labels is not None:
        if len(labels) != len(signals):
            problems.add(f"{len(labels)} labels for {len(signals)} signals", (*base, "labels"))
        else:
            for s, label in zip(signals, labels, strict=True):
                s["label"] = label
    x = _signal(spec["x"], (*base, "x"), widths, problems) if "x" in spec else None
    if x is not None and x["component"] is None and widths.get(x["name"], 1) > 1:
        problems.add(
            f"x: {x['name']} has width {widths[x['name']]}; an axis is one component: "
            f"write {x['name']}[i]",
            (*base, "x"),
        )
    hlines = []
    for k, line in enumerate(spec.get("hlines", [])):
        value, label = (
            (line.get("value"), line.get("label", "")) if isinstance(line, dict) else (line, "")
        )
        where = (*base, "hlines", k, "value") if isinstance(line, dict) else (*base, "hlines", k)
        try:
            hlines.append({"value": _finite(reader, value, where), "label": label})
        except ValueProblem as exc:
            problems.add(exc.message and f"reference line: {exc.message}", exc.path)
        except (TypeError, ValueError):
            problems.add("a reference line is one number", (*base, "hlines", k))
    markers = []
    for k, marker in enumerate(spec.get("markers", [])):
        path = (*base, "markers", k)
        try:
            value = _finite(reader, marker.get("reaches"), (*path, "reaches"))
        except ValueProblem as exc:
            problems.add(exc.message and f"marker: {exc.message}", exc.path)
            continue
        except (TypeError, ValueError):
            problems.add("a marker's `reaches` is one number", (*path, "reaches"))
            continue
        signal = _signal(marker["signal"], (*path, "signal"), widths, problems)
        markers.append({"signal": signal, "value": value, "label": marker.get("label", "")})
    return {
        "title": spec.get("title", ""),
        "signals": signals,
        "x": x,
        "xlabel": spec.get("xlabel", ""),
        "ylabel": spec.get("ylabel", ""),
        "hlines": hlines,
        "markers": markers,
    }


def _finite(reader: Reader, raw: Any, path: tuple) -> float:
    """A value read as one finite number (saved in metadata.json, which has no NaN or inf).

    ValueProblem when it is not finite; TypeError or ValueError when it is no number.
    """
    value = float(reader.read(raw, path=path))
    if not math.isfinite(value):
        raise ValueProblem(f"must be a finite number, got {value!r}", path)
    return value


def _signal(text: str, path: tuple, widths: dict[str, int], problems: Problems) -> dict[str, Any]:
    name, component = _split(text)
    width = widths.get(name)
    if width is not None and component is not None and component >= width:
        problems.add(
            f"{name} has width {width}: component [{component}] does not exist "
            f"(components are 0 to {width - 1})",
            path,
        )
    return {"name": name, "component": component, "label": ""}


def _file_name(title: str, index: int) -> str:
    slug = re.sub(r"[^A-Za-z0-9]+", "_", title).strip("_").lower()
    return slug or f"plot_{index + 1}"
