"""Figures of a run, drawn from the plot spec a diagram file gives (its ``plots`` section).

The spec is the resolved one that :mod:`blocks.diagram_file.plots` produces and
that ``metadata.json`` keeps, so that a saved run can be redrawn without the
diagram. A spec read back from a file is untrusted: :func:`check_plots` refuses
any other shape, naming where, and the PNG names are made here
(:func:`png_names`), never taken as paths from the spec. Figures are drawn with
matplotlib's Agg canvas (no display, no global pyplot state) into memory first,
so that a plot that cannot be drawn writes nothing.
"""

from __future__ import annotations

import io
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from blocks.curve_envelope import drawn_points
from blocks.engine.results import Results, write_atomic
from blocks.engine.results_reading import json_kind
from blocks.errors import BlocksError

#: Pixels per inch of the PNG files.
DPI = 120

#: Longest PNG name stem made (file systems refuse names over 255 bytes).
MAX_STEM = 100

#: Caps on a plot spec read from a file: counts of things and lengths of texts.
MAX_PLOTS, MAX_AXES, MAX_SIGNALS, MAX_HLINES, MAX_TEXT = 100, 20, 100, 100, 2000

#: Most curves one axes draws (components times members).
MAX_CURVES = 500

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


class PlotError(BlocksError, ValueError):
    """A plot that cannot be drawn: it names a signal the results do not hold, or the like."""


class PlotSpecError(PlotError):
    """A plot spec of another shape than the one a run saves; the message says where."""


# -- the spec ---------------------------------------------------------------------------------


def check_plots(plots: object) -> list[dict[str, Any]]:
    """``plots`` if it has the shape of a saved plot spec, else PlotSpecError naming the place.

    The message starts with the path in the spec, ``plots[1].axes[0].signals[2].name: ...``.
    """
    _list(plots, "plots", MAX_PLOTS)
    for i, plot in enumerate(plots):  # type: ignore[arg-type]
        where = f"plots[{i}]"
        _dict(plot, where)
        _text(plot, "title", where)
        _text(plot, "file", where)
        axes = plot.get("axes")
        _list(axes, f"{where}.axes", MAX_AXES, empty=False)
        for j, spec in enumerate(axes):
            _check_axes(spec, f"{where}.axes[{j}]")
    return plots  # type: ignore[return-value]


def _check_axes(spec: object, where: str) -> None:
    _dict(spec, where)
    for key in ("title", "xlabel", "ylabel"):
        _text(spec, key, where)
    signals = spec.get("signals")
    _list(signals, f"{where}.signals", MAX_SIGNALS)
    for k, signal in enumerate(signals):
        _check_signal(signal, f"{where}.signals[{k}]")
    if spec.get("x") is not None:
        _check_signal(spec["x"], f"{where}.x")
    markers = spec.get("markers", [])
    _list(markers, f"{where}.markers", MAX_HLINES)
    for k, marker in enumerate(markers):
        at = f"{where}.markers[{k}]"
        _dict(marker, at)
        _check_signal(marker.get("signal"), f"{at}.signal")
        _finite(marker.get("value"), f"{at}.value")
        _text(marker, "label", at)
    hlines = spec.get("hlines", [])
    _list(hlines, f"{where}.hlines", MAX_HLINES)
    for k, line in enumerate(hlines):
        _dict(line, f"{where}.hlines[{k}]")
        _finite(line.get("value"), f"{where}.hlines[{k}].value")
        _text(line, "label", f"{where}.hlines[{k}]")


def _finite(value: object, where: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        _refuse(where, "a number", value)
    if not math.isfinite(value):
        raise PlotSpecError(f"{where}: {value!r} is not a finite number")


def _check_signal(signal: object, where: str) -> None:
    _dict(signal, where)
    name = signal.get("name")
    if not isinstance(name, str) or not name or len(name) > MAX_TEXT or not name.isprintable():
        _refuse(f"{where}.name", "a signal name", name)
    component = signal.get("component")
    if component is not None and (type(component) is not int or component < 0):
        _refuse(f"{where}.component", "null or a component number 0, 1, ...", component)
    _text(signal, "label", where)


def _dict(value: object, where: str) -> None:
    if not isinstance(value, dict):
        _refuse(where, "an object", value)


def _list(value: object, where: str, cap: int, *, empty: bool = True) -> None:
    if not isinstance(value, list):
        _refuse(where, "a list", value)
    if not empty and not value:
        raise PlotSpecError(f"{where}: is empty")
    if len(value) > cap:
        raise PlotSpecError(f"{where}: has {len(value)} entries, more than the cap of {cap}")


def _text(mapping: dict[str, Any], key: str, where: str) -> None:
    value = mapping.get(key)
    if value is None:
        return
    if not isinstance(value, str):
        _refuse(f"{where}.{key}", "a string", value)
    if len(value) > MAX_TEXT:
        raise PlotSpecError(
            f"{where}.{key}: is {len(value)} characters long, more than the cap of {MAX_TEXT}"
        )


def _refuse(where: str, wanted: str, got: object) -> None:
    raise PlotSpecError(f"{where}: expected {wanted}, got {json_kind(got)}")


# -- file names -------------------------------------------------------------------------------


def png_names(plots: Sequence[dict[str, Any]]) -> list[str]:
    """The PNG file name of each plot: its ``file`` (else its title) made safe, short, unique.

    A name holds only letters, digits, ``_``, ``-`` and inner dots, at most
    :data:`MAX_STEM` of them before ``.png``, so it is never a path (no ``/``,
    no ``..``), never hidden, never too long for the file system; names that
    collide (ignoring case) get ``_2``, ``_3``, ...
    """
    names: list[str] = []
    seen: set[str] = set()
    for i, plot in enumerate(plots):
        stem = safe_stem(plot.get("file") or plot.get("title") or "", i)
        unique, n = stem, 1
        while unique.lower() in seen:
            n += 1
            unique = f"{stem[: MAX_STEM - len(str(n)) - 1]}_{n}"
        seen.add(unique.lower())
        names.append(f"{unique}.png")
    return names


def safe_stem(text: str, index: int) -> str:
    """``text`` as a file name stem: unsafe runs become ``_``, cut to :data:`MAX_STEM`."""
    stem = _UNSAFE.sub("_", text).lstrip("._-")[:MAX_STEM].rstrip("._-")
    return stem or f"plot_{index + 1}"


# -- drawing ----------------------------------------------------------------------------------


def draw_plots(
    results: Results, plots: Sequence[dict[str, Any]], directory: str | os.PathLike[str]
) -> list[Path]:
    """Draw every plot of ``plots`` from ``results`` into ``directory``; the PNG paths.

    Every figure is drawn before any file is written, so a PlotError writes nothing.
    """
    out = Path(directory)
    images = render_plots(results, plots)
    out.mkdir(parents=True, exist_ok=True)
    return [write_atomic(out / name, data) for name, data in images]


def render_plots(results: Results, plots: Sequence[dict[str, Any]]) -> list[tuple[str, bytes]]:
    """Each plot as ``(file name, PNG bytes)``, names from :func:`png_names`."""
    images = []
    for i, (plot, name) in enumerate(zip(plots, png_names(plots), strict=True)):
        try:
            images.append((name, render_plot(results, plot)))
        except PlotError as exc:
            raise PlotError(f"plot {i + 1} ({name}): {exc}") from None
        except (ValueError, TypeError, OverflowError, RuntimeError) as exc:  # matplotlib refuses
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise PlotError(f"plot {i + 1} ({name}): matplotlib cannot draw it: {reason}") from None
    return images


def draw_plot(results: Results, plot: dict[str, Any], path: Path) -> Path:
    """One figure, written to ``path``."""
    return write_atomic(path, render_plot(results, plot))


def render_plot(results: Results, plot: dict[str, Any]) -> bytes:
    """One figure as PNG bytes: its axes stacked, sharing the time axis."""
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
    title = plot.get("title") or ""
    status = results.status
    if status != "completed":
        title = f"{title} (run {status})".strip()
        for ax in grid[:, 0]:
            _mark_stop(ax, results)
        figure.text(0.01, 0.01, stop_text(results)[:160], color="red", fontsize=8)
    figure.suptitle(title, color="red" if status != "completed" else "black")
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _all_time(axes_specs: Sequence[dict[str, Any]]) -> bool:
    return all(spec.get("x") is None for spec in axes_specs)


def _draw_axes(ax: Any, results: Results, spec: dict[str, Any]) -> None:
    x_spec = spec.get("x")
    curves = [c for signal in spec["signals"] for c in _curves(results, signal, x_spec)]
    if len(curves) > MAX_CURVES:
        raise PlotError(f"an axes would draw {len(curves)} curves, more than {MAX_CURVES}")
    for label, (x, y) in curves:
        ax.plot(x, y, label=label, linewidth=1.3)
    for line in spec.get("hlines", []):
        ax.axhline(
            line["value"], color="0.35", linestyle="--", linewidth=1.0, label=line.get("label")
        )
    if x_spec is None and results.members is None:
        for marker in spec.get("markers", []):
            _draw_marker(ax, results, marker)
    ax.set_title(spec.get("title") or "", fontsize=10)
    ax.set_xlabel(spec.get("xlabel") or ("time (s)" if x_spec is None else _name(x_spec)))
    names = [_name(signal) for signal in spec["signals"]]
    units = {_name(signal): results.units.get(signal["name"], "") for signal in spec["signals"]}
    ax.set_ylabel(spec.get("ylabel") or units_label(names, units))
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")


def _curves(results: Results, signal: dict[str, Any], x_spec: dict[str, Any] | None):
    """``(label, (x, y))`` for each component (and member) the signal spec selects."""
    values = _values(results, signal["name"])
    times = results.times.get(signal["name"], results.t)
    if x_spec is not None:
        x_values = _values(results, x_spec["name"])
        xs = x_values[..., _component(x_spec, x_values)]
        if xs.shape[-1] != values.shape[-2]:
            raise PlotError(
                f"x {_name(x_spec)} has {xs.shape[-1]} samples and {signal['name']} "
                f"{values.shape[-2]}: they were recorded at different rates"
            )
    else:
        xs = None
    c = signal.get("component")
    components = [_component(signal, values)] if c is not None else range(values.shape[-1])
    explicit = signal.get("label")
    for c in components:
        if explicit:
            label = explicit if len(components) == 1 else f"{explicit}[{c}]"
        else:
            label = signal["name"] if values.shape[-1] == 1 else f"{signal['name']}[{c}]"
        if results.members is None:
            x = times if xs is None else xs
            yield label, drawn_points(x, values[:, c], time=xs is None)
        else:
            for m in range(values.shape[0]):
                x = times if xs is None else xs[m]
                yield f"{label}, member {m}", drawn_points(x, values[m, :, c], time=xs is None)


def _component(spec: dict[str, Any], values: np.ndarray) -> int:
    """The component a spec selects (0 if none), checked against the signal's width."""
    c = spec.get("component") or 0
    if c >= values.shape[-1]:
        raise PlotError(
            f"{spec['name']} has width {values.shape[-1]}: component [{c}] does not exist"
        )
    return c


def _values(results: Results, name: str) -> np.ndarray:
    if name not in results:
        known = ", ".join(results.signals)[:300] or "(none)"
        raise PlotError(f"the plot needs {name!r}, which was not recorded (recorded: {known})")
    return np.asarray(results[name])


def _name(spec: dict[str, Any]) -> str:
    c = spec.get("component")
    return spec["name"] if c is None else f"{spec['name']}[{c}]"


def units_label(names: Sequence[str], units: dict[str, str]) -> str:
    """A y label that says the quantity: ``arm.x[0], trajectory.xd[0] (m)``.

    One unit shared by every name is said once; otherwise each name has its own.
    """
    shared = {units.get(n, "") for n in names}
    if len(shared) == 1 and "" not in shared:
        return f"{', '.join(names)} ({shared.pop()})"
    return ", ".join(f"{n} ({units[n]})" if units.get(n) else n for n in names)


def first_reach(t: np.ndarray, y: np.ndarray, value: float) -> float | None:
    """The first time ``y`` reaches ``value`` from the side it starts on (None if never)."""
    if len(y) == 0 or not math.isfinite(y[0]):
        return None
    side = np.sign(y[0] - value)
    hits = np.nonzero(np.sign(y - value) != side)[0] if side else np.array([0])
    return float(t[hits[0]]) if len(hits) else None


def _draw_marker(ax: Any, results: Results, marker: dict[str, Any]) -> None:
    signal = marker["signal"]
    values = _values(results, signal["name"])
    y = values[:, _component(signal, values)]
    t = results.times.get(signal["name"], results.t)
    at = first_reach(t, y, marker["value"])
    if at is None:
        return
    label = marker.get("label") or f"{_name(signal)} = {marker['value']:g}"
    ax.axvline(at, color="0.2", linestyle=":", linewidth=1.2, label=f"{label}, t = {at:.4g} s")


def _mark_stop(ax: Any, results: Results) -> None:
    """A red line where a run that did not complete stopped."""
    if len(results.t):
        ax.axvline(results.t[-1], color="red", linewidth=1.2, alpha=0.8)


def stop_text(results: Results) -> str:
    """How a run that did not complete ended: ``run failed at t = 2.5 s: <first error line>``."""
    where = f" at t = {results.t[-1]:.6g} s" if len(results.t) else ""
    error = results.metadata.get("error")
    reason = f": {str(error).splitlines()[0]}" if error else ""
    return f"run {results.status}{where}{reason}"
