"""What a report shows of a results folder: its signals, its drawing, its figures, its metadata.

A results folder may come from anywhere, so it is read as ``blocks plot`` reads
it (:meth:`Results.load`: within caps, nothing unpickled, shapes checked), and the
diagram is drawn without running any of its code (``resolve_code=False``). What
cannot be drawn or read is said on the page, not raised: a report of a run whose
FMU has since moved still shows the signals.
"""

from __future__ import annotations

import base64
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from blocks.engine.results import Results

#: Most samples one signal keeps on the page; a longer one keeps every k-th row (said on the
#: page). 200,000 rows of a 2-wide signal are 4.3 MB of base64.
MAX_POINTS = 200_000

#: Most members of a members run drawn per signal (each is a trace of its own).
MAX_MEMBERS = 20

#: Largest PNG embedded (bytes); a bigger one is named on the page but left out.
MAX_FIGURE_BYTES = 20 * 2**20


@dataclass(frozen=True)
class Figure:
    """A PNG of the run (a plot of its diagram, or an analysis figure), to embed."""

    name: str
    png: bytes


@dataclass
class ReportContent:
    """Everything a report page shows, read from one results folder."""

    title: str
    results: Results
    svg: str | None
    drawing_note: str
    figures: list[Figure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def read_content(
    folder: Path,
    *,
    extra_figures: Iterable[Path] = (),
) -> ReportContent:
    """Read the results folder ``folder`` (and PNGs of ``extra_figures``: files or folders)."""
    results = Results.load(folder)
    title = str(results.metadata.get("diagram") or folder.name)
    svg, drawing_note = draw_run_diagram(folder, results.metadata)
    content = ReportContent(title, results, svg, drawing_note)
    for source in [folder, *extra_figures]:
        for png in _pngs(source):
            size = png.stat().st_size
            if size > MAX_FIGURE_BYTES:
                content.notes.append(f"{png.name} left out: {size / 2**20:.0f} MB")
                continue
            content.figures.append(Figure(png.name, png.read_bytes()))
    return content


def _pngs(source: Path) -> list[Path]:
    """The PNG files of a folder (sorted), or a PNG file itself."""
    if source.is_dir():
        return sorted(p for p in source.iterdir() if p.suffix.lower() == ".png" and p.is_file())
    return [source] if source.is_file() else []


def draw_run_diagram(folder: Path, metadata: dict[str, Any]) -> tuple[str | None, str]:
    """The SVG drawing of the diagram a run ran, and a note on where it came from (or why not).

    The original file is drawn when it still holds what was run (its relative paths, to an
    FMU say, resolve from there); otherwise the copy in the results folder. The run's
    overrides are applied. No code of the diagram runs.
    """
    from blocks.diagram_file import load_diagram
    from blocks.diagram_file.drawing import diagram_svg

    copies = [folder / n for n in ("diagram.yaml", "diagram.ssp") if (folder / n).is_file()]
    if not copies:
        return None, "No drawing: the results folder holds no copy of the diagram (diagram.yaml)."
    copy = copies[0]
    source = copy
    original = metadata.get("diagram_file")
    if isinstance(original, str) and _same_bytes(Path(original), copy):
        source = Path(original)
    overrides = metadata.get("overrides")
    overrides = overrides if isinstance(overrides, dict) else {}
    try:
        loaded = load_diagram(source, overrides=overrides, resolve_code=False)
        return diagram_svg(loaded.diagram), f"Drawn from {source}."
    except Exception as exc:  # an untrusted folder's file: the page says why, and goes on
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return None, f"The diagram could not be drawn from {source}: {first}"


def _same_bytes(a: Path, b: Path) -> bool:
    try:
        return os.path.getsize(a) == os.path.getsize(b) and a.read_bytes() == b.read_bytes()
    except OSError:
        return False


def signals_payload(results: Results, max_points: int = MAX_POINTS) -> dict[str, Any]:
    """The recorded signals as the page's script reads them: float64 arrays in base64.

    ``times`` holds each distinct time base once; every signal names its own, and holds one
    array per component (per member, up to :data:`MAX_MEMBERS`, in a members run). A signal
    longer than ``max_points`` keeps every k-th row, with k said in ``stride``.
    """
    units = results.units
    times: dict[str, str] = {}
    time_keys: dict[int, str] = {}
    signals: dict[str, Any] = {}
    for name, values in results.signals.items():
        t = results.times.get(name, results.t)
        stride = max(1, -(-len(t) // max_points)) if max_points > 0 else 1
        key = time_keys.get(id(t))
        if key is None:
            key = f"t{len(time_keys)}"
            time_keys[id(t)] = key
        times.setdefault(f"{key}/{stride}", _encode(t[::stride]))
        members = values if results.members else values[np.newaxis]
        shown = members[:MAX_MEMBERS]
        block, port = _source(name)
        signals[name] = {
            "block": block,
            "port": port,
            "time": f"{key}/{stride}",
            "stride": stride,
            "rows": len(t),
            "width": int(values.shape[-1]),
            "unit": units.get(name, ""),
            "members": int(results.members) if results.members else None,
            "members_shown": len(shown),
            "components": [
                [_encode(member[::stride, i]) for i in range(values.shape[-1])] for member in shown
            ],
        }
    return {"times": times, "signals": signals}


def _source(name: str) -> tuple[str, str]:
    """The block and port a signal comes from: ``arm.x`` (or ``recorder2.arm.x``) -> arm, x."""
    parts = name.split(".")
    if len(parts) < 2:
        return name, ""
    return parts[-2], parts[-1]


def _encode(values: np.ndarray) -> str:
    """Little-endian float64 bytes in base64 (what a Float64Array reads on every browser)."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f8").tobytes()).decode("ascii")
