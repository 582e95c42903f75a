"""What a report shows of a results folder: its signals, its drawing, its figures, its metadata.

A results folder may come from anywhere, so it is read as ``blocks plot`` reads
it (:meth:`Results.load`: within caps, nothing unpickled, shapes checked), and
its other files (the PNGs, the diagram's copy) as that reads its files: only a
regular file of the folder, no link followed, no device or FIFO opened, within a
size (:mod:`blocks.engine.untrusted_files`). The diagram is drawn without running
any of its code (``resolve_code=False``). What cannot be drawn or read is said on
the page, not raised: a report of a run whose FMU has since moved still shows the
signals.
"""

from __future__ import annotations

import base64
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from blocks.engine.results import Results
from blocks.engine.scoped_names import owner_and_member
from blocks.engine.untrusted_files import (
    UntrustedFileError,
    UntrustedFolder,
    read_file,
    size_text,
)
from blocks.errors import DiagramError

if TYPE_CHECKING:
    from blocks.report.views import View

#: Most samples one signal keeps on the page; a longer one keeps every k-th row (said on the
#: page). 200,000 rows of a 2-wide signal are 4.3 MB of base64.
MAX_POINTS = 200_000

#: Most members of a members run drawn per signal (each is a trace of its own).
MAX_MEMBERS = 20

#: Largest PNG embedded (bytes); a bigger one is named on the page but left out.
MAX_FIGURE_BYTES = 20 * 2**20

#: Most PNGs embedded, and most bytes of them in all; those past either are named and left out.
MAX_FIGURES, MAX_FIGURES_BYTES = 100, 200 * 2**20

#: Largest copy of a diagram read to draw it (a diagram file is a few kB; an SSP package with
#: its FMUs may be some MB).
MAX_DIAGRAM_BYTES = 256 * 2**20

#: The first bytes of every PNG file.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: The copies of its diagram that a run keeps in its folder, in the order they are looked for.
DIAGRAM_COPIES = ("diagram.yaml", "diagram.ssp")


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
    views: list[View]
    drawing_note: str
    figures: list[Figure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def svg(self) -> str | None:
        """The drawing of the diagram's top level (None: it could not be drawn)."""
        return self.views[0].svg if self.views else None


def read_content(
    folder: Path,
    *,
    extra_figures: Iterable[Path] = (),
) -> ReportContent:
    """Read the results folder ``folder`` (and PNGs of ``extra_figures``: files or folders)."""
    results = Results.load(folder)
    title = str(results.metadata.get("diagram") or folder.name)
    with UntrustedFolder(folder) as files:
        views, drawing_note, notes = draw_run_diagram(
            files, results.metadata, list(results.signals)
        )
        content = ReportContent(title, results, views, drawing_note, notes=notes)
        _add_figures(content, files, files.names())
    for source in extra_figures:
        if source.is_dir():
            with UntrustedFolder(source) as files:
                _add_figures(content, files, files.names())
        else:
            with UntrustedFolder(source.parent) as files:
                _add_figures(content, files, [source.name])
    return content


def _add_figures(content: ReportContent, files: UntrustedFolder, names: list[str]) -> None:
    """Embed the PNGs among ``names`` of ``files``; what is not embedded is named in a note."""
    for name in (n for n in names if n.lower().endswith(".png")):
        where = files.path / name
        if len(content.figures) >= MAX_FIGURES:
            content.notes.append(f"left out: {where}: more than {MAX_FIGURES} figures")
            continue
        try:
            png = files.read(name, MAX_FIGURE_BYTES)
        except UntrustedFileError as exc:
            content.notes.append(f"left out: {exc}")
            continue
        embedded = sum(len(f.png) for f in content.figures)
        if not png.startswith(PNG_SIGNATURE):
            content.notes.append(f"left out: {where}: is not a PNG image")
        elif embedded + len(png) > MAX_FIGURES_BYTES:
            content.notes.append(
                f"left out: {where}: the figures take more than {size_text(MAX_FIGURES_BYTES)}"
            )
        else:
            content.figures.append(Figure(name, png))


def draw_run_diagram(
    files: UntrustedFolder, metadata: dict[str, Any], signal_names: list[str]
) -> tuple[list[View], str, list[str]]:
    """The drawings of the diagram a run ran (its top level, then the inside of each
    subsystem: :func:`~blocks.report.views.report_views`, for a run that recorded
    ``signal_names``), a note on where they came from (or why not), and notes for the page.

    The original file is drawn when it still holds what was run (its relative paths, to an
    FMU say, resolve from there); otherwise the copy in the results folder. The original is
    only compared with the copy, byte for byte, as a regular file of the copy's size (its
    path comes from metadata.json, so it may name anything). The run's overrides are
    applied. No code of the diagram runs.
    """
    copy_name = next((n for n in DIAGRAM_COPIES if files.exists(n)), None)
    if copy_name is None:
        return [], "No drawing: the results folder holds no copy of the diagram (diagram.yaml).", []
    copy = files.path / copy_name
    try:
        text = files.read(copy_name, MAX_DIAGRAM_BYTES)
    except UntrustedFileError as exc:
        return [], f"No drawing: {exc}.", []
    source = copy
    original = metadata.get("diagram_file")
    if isinstance(original, str) and original and _holds(Path(original), text):
        source = Path(original)
    from blocks.report.views import report_views

    overrides = metadata.get("overrides")
    overrides = overrides if isinstance(overrides, dict) else {}
    try:
        loaded = _load(source, text, overrides, yaml=copy_name == "diagram.yaml")
        views, notes = report_views(loaded.diagram, signal_names)
        return views, f"Drawn from {source}.", notes
    except DiagramError as exc:
        return [], f"The diagram could not be drawn from {source}: {_failure(exc)}", []
    except Exception as exc:  # an untrusted folder's file: the page says why, and goes on
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return [], f"The diagram could not be drawn from {source}: {first}", []


def _failure(exc: DiagramError) -> str:
    """What went wrong in a diagram, for the page: where, and why unless a block could not be
    built, since a block that reads a file when built (``from_file``'s table) may quote it and
    that file is whatever the folder's sender put where the diagram says."""
    first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if exc.block is None:
        return first
    where = f"{exc.location}: " if exc.location else ""
    return (
        f"{where}block {exc.block!r} cannot be built (why is not shown here, since it may "
        "quote a file the diagram reads: `blocks check` on the diagram says)"
    )


def _load(source: Path, text: bytes, overrides: dict[str, Any], *, yaml: bool) -> Any:
    """The diagram of ``text`` (the bytes of ``source``: YAML, or else an SSP package), its
    relative paths from there."""
    from blocks.diagram_file import load_diagram
    from blocks.diagram_file.loader import load_text

    if yaml:
        return load_text(
            text.decode("utf-8"),
            str(source),
            overrides=overrides,
            folder=source.parent,
            resolve_code=False,
        )
    # Another format (an SSP package) is read by its loader from the file: it is the one
    # just compared, or the copy just checked to be a regular file of the folder.
    return load_diagram(source, overrides=overrides, resolve_code=False)


def _holds(path: Path, expected: bytes) -> bool:
    """Whether the regular file ``path`` holds exactly ``expected`` (read no further than that)."""
    try:
        return read_file(path, len(expected), follow_symlinks=True) == expected
    except (UntrustedFileError, OSError, ValueError):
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
    """The block and port a signal comes from: ``arm.x`` -> arm, x; a block inside a
    subsystem keeps its scoped name (``controller.impedance.xa`` -> controller.impedance, xa).
    The key of a signal that two recorders log, ``recorder2.arm.x``, names no block."""
    block, port = owner_and_member(name)
    return (block, port) if block else (name, "")


def _encode(values: np.ndarray) -> str:
    """Little-endian float64 bytes in base64 (what a Float64Array reads on every browser)."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f8").tobytes()).decode("ascii")
