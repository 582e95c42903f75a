"""Loading a diagram file: text -> checked :class:`~blocks.engine.diagram.Diagram` and run settings.

The stages, each reporting all the mistakes it finds before the next starts:
YAML syntax; the schema (unknown keys, wrong shapes); parameters, base step,
duration; blocks (types, parameters, constructors); connections and records;
unconnected inputs, algebraic loops and sample times; plots. The ``sweep`` section is
checked with the connections and records.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from blocks.design.spec import FitSpec, TuneSpec
from blocks.diagram_file.build_blocks import build_blocks
from blocks.diagram_file.design_sections import read_fit, read_tune
from blocks.diagram_file.limits import MAX_BLOCKS
from blocks.diagram_file.locate import Mark, Source, read_source
from blocks.diagram_file.parameters import (
    apply_overrides,
    evaluate_parameters,
    override_data,
    read_overrides,
)
from blocks.diagram_file.plots import plotted_signals, resolve_plots
from blocks.diagram_file.problems import DiagramFileError, Problems
from blocks.diagram_file.run_size import check_run_size
from blocks.diagram_file.schema import schema_errors
from blocks.diagram_file.subsystems import Loading, Scope, search_folders
from blocks.diagram_file.sweep_section import read_sweep
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.diagram_file.wiring import (
    check_schedule,
    check_unconnected,
    connect_all,
    record_all,
)
from blocks.engine.continuous.options import SolverOptions
from blocks.engine.diagram import Diagram, jsonable, parse_endpoint
from blocks.engine.subsystem import flatten
from blocks.errors import DiagramError, ParameterError
from blocks.sweep.spec import SweepSpec

#: Entry-point group of other diagram file formats: a suffix (``ssp``) -> a function called
#: as :func:`load_diagram` is, returning a DiagramFile (``fmu.ssp.to_diagram:load_diagram``).
FORMATS_GROUP = "blocks.diagram_formats"


@dataclass
class DiagramFile:
    """A loaded diagram file: the diagram and how the file says to run and show it.

    ``base_step`` and ``duration`` are in seconds (``base_step`` None: the
    engine's default); ``plots`` is the resolved plot spec saved with results;
    ``locations`` gives each block's ``FILE:LINE:COLUMN``. ``imported`` lists
    the ``module:function`` references imported; ``unresolved`` those left
    unimported (loaded with ``resolve_code=False``), each as
    ``FILE:LINE:COLUMN: module:function``.
    """

    diagram: Diagram
    path: str
    base_step: float | None
    duration: float | None
    parameters: dict[str, Any]
    plots: list[dict[str, Any]]
    recorded: list[str]
    locations: dict[str, str] = field(default_factory=dict)
    imported: list[str] = field(default_factory=list)
    unresolved: list[str] = field(default_factory=list)
    overrides: dict[str, Any] = field(default_factory=dict)
    #: Things that are not mistakes but look like one (``FILE:LINE:COLUMN: warning: ...``).
    warnings: list[str] = field(default_factory=list)
    #: The ``solver:`` section (None: the engine's default solver).
    solver: SolverOptions | None = None
    #: The ``sweep:`` section (None: the file has none; see :mod:`blocks.sweep`).
    sweep: SweepSpec | None = None
    #: The ``tune:`` and ``fit:`` sections (None: none; see :mod:`blocks.design`).
    tune: TuneSpec | None = None
    fit: FitSpec | None = None
    #: The files it reads besides itself: tables, FMUs, the modules of its ``module:function``
    #: references (:mod:`blocks.diagram_file.files_read`).
    files: list[str] = field(default_factory=list)
    #: The parameters of its subsystems, by scoped name (``controller.Kp``).
    subsystem_parameters: dict[str, Any] = field(default_factory=dict)

    def metadata(self) -> dict[str, Any]:
        """What a run's metadata.json should say about the file (JSON-ready)."""
        meta = {
            "diagram_file": self.path,
            "parameters": jsonable(self.parameters),
            "overrides": dict(self.overrides),
            "plots": self.plots,
        }
        if self.subsystem_parameters:
            meta["subsystem_parameters"] = jsonable(self.subsystem_parameters)
        return meta


def load_diagram(
    path: str | os.PathLike[str],
    *,
    overrides: Mapping[str, Any] | None = None,
    duration: float | None = None,
    resolve_code: bool = True,
    search_path: Sequence[str | os.PathLike[str]] | None = None,
) -> DiagramFile:
    """Load and check the diagram file at ``path``; DiagramFileError lists every mistake.

    ``overrides`` maps ``NAME`` (a parameter) or ``block.param`` to a value:
    text, read as ``--set NAME=VALUE`` reads it, or a number, a list of numbers,
    a numpy array or ``Members``; ``duration`` (s) replaces the file's.
    ``resolve_code`` imports the modules that ``module:function`` references
    name (their code runs): the diagram can run. False imports nothing: each
    reference is checked as text and its module looked up without running it,
    and the blocks get a placeholder that refuses to be called (check, show).
    """
    file = Path(path)
    suffix = file.suffix.lower().lstrip(".")  # YAML skips the entry-point lookup (5 ms)
    other = suffix not in ("yaml", "yml")
    for entry in entry_points(group=FORMATS_GROUP, name=suffix) if other else []:
        return entry.load()(file, overrides=overrides, duration=duration, resolve_code=resolve_code)
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        message = "no such diagram file" + shipped_hint(file.name)
        raise DiagramError(message, location=str(file)) from exc
    except IsADirectoryError as exc:
        raise DiagramError("is a folder; give a diagram file (YAML)", location=str(file)) from exc
    except UnicodeDecodeError as exc:
        raise DiagramError(
            f"not a diagram file: not UTF-8 text (byte {exc.start})", location=str(file)
        ) from exc
    except OSError as exc:
        raise DiagramError(
            f"cannot read the diagram file: {exc.strerror or exc}", location=str(file)
        ) from exc
    return load_text(
        text,
        str(file),
        overrides=overrides,
        duration=duration,
        folder=file.parent,
        resolve_code=resolve_code,
        search_path=search_path,
    )


def shipped_hint(name: str) -> str:
    """Where the diagram of that name shipped with the package is, if there is one."""
    from importlib import resources

    if not name.endswith((".yaml", ".yml")):
        return ""
    candidates = [Path(__file__).resolve().parents[2] / "diagrams" / name]  # a source checkout
    with contextlib.suppress(ModuleNotFoundError, TypeError):
        candidates.insert(0, Path(str(resources.files("blocks.diagrams").joinpath(name))))
    for shipped in candidates:
        if shipped.is_file():
            return f"; blocks ships one of that name: {shipped}"
    return ""


def load_text(
    text: str,
    filename: str = "<diagram>",
    *,
    overrides: Mapping[str, Any] | None = None,
    duration: float | None = None,
    folder: Path | None = None,
    resolve_code: bool = True,
    search_path: Sequence[str | os.PathLike[str]] | None = None,
) -> DiagramFile:
    """Load a diagram from YAML ``text``; ``filename`` names it in messages (see load_diagram).

    ``folder`` is the file's folder: what its relative paths mean, and where its
    subsystem files may come from (the working folder when None).
    """
    try:
        source, errors = read_source(text, filename, caps={"blocks": MAX_BLOCKS})
    except DiagramFileError:
        raise
    except DiagramError as exc:
        raise DiagramFileError([exc]) from exc
    problems = Problems(source)  # its hints are shared with the reader's: one budget
    problems.extend(errors)
    problems.extend(schema_errors(source))
    problems.raise_if_any()
    data: dict[str, Any] = source.data
    _refuse_interface(source, problems)
    overrides = dict(overrides or {})
    inner = apply_overrides(source, read_overrides(overrides, problems), problems)
    problems.raise_if_any()
    overrides = {k: override_data(v) for k, v in overrides.items()}  # as metadata.json says

    reader = Reader(env={}, folder=folder, resolve_code=resolve_code, hints=problems.hints)
    parameters = evaluate_parameters(source, reader, problems)
    base_step = _seconds(data, "base_step", reader, problems)
    solver = _solver_section(data.get("solver"), reader, problems)
    file_duration = _seconds(data, "duration", reader, problems)
    if duration is not None and not (duration > 0 and math.isfinite(duration)):
        problems.add(f"the duration must be positive, got {duration!r}", Mark("--duration", 0, 0))

    root = (folder if folder is not None else Path()).resolve()
    loading = Loading((root,), search_folders(search_path), reader.files, reader.imported)
    itself = ((root / Path(filename).name, filename),) if folder is not None else ()
    scope = Scope("", problems, reader, loading, itself, inner=inner)
    diagram = Diagram(data.get("name", Path(filename).stem), data.get("description", ""))
    blocks = data["blocks"]
    loading.blocks = len(blocks)
    build_blocks(blocks, reader, diagram, problems, scope)
    declared = set(blocks)
    connect_all(data.get("connections", []), diagram, declared, problems)

    plots = data.get("plots", [])
    signals, period = _record_section(data.get("record", []), reader, problems)
    recorded = record_all(signals + plotted_signals(plots), period, diagram, declared, problems)

    sweep = read_sweep(data.get("sweep"), reader, problems, diagram)
    tune = read_tune(data.get("tune"), reader, problems, diagram)
    fit = read_fit(data.get("fit"), reader, problems, diagram)
    if not problems and set(blocks) <= set(diagram.blocks):
        check_unconnected(diagram, problems)
    flat = diagram
    if not problems:
        try:
            flat = flatten(diagram)
        except DiagramError as exc:  # a flat name taken twice
            place = loading.places.get(exc.block or "")
            if place is not None:
                place.add(exc.message, block=exc.block)
            else:
                problems.add(exc.message, ())
    if not problems:
        base_step = check_schedule(flat, base_step, problems, loading.places) or base_step

    widths = {s: _width(diagram, s) for s in recorded}
    warnings = [
        f"{source.key_at(('parameters', name))}: warning: parameter {name!r} is never used"
        for name in parameters
        if name not in reader.used
    ]
    warnings += [f"{source.at(path)}: warning: {note}" for note, path in reader.notes]
    warnings += loading.warnings
    if not problems and base_step:
        warnings += _run_size(
            source, (duration, file_duration), base_step, widths, period, flat, problems
        )
    resolved = resolve_plots(plots, widths, reader, problems)
    problems.raise_if_any()
    return DiagramFile(
        diagram=flat,
        path=filename,
        base_step=base_step if "base_step" in data else None,
        duration=duration if duration is not None else file_duration,
        parameters=parameters,
        plots=resolved,
        recorded=recorded,
        locations={
            name: str(place.problems.source.key_at(("blocks", place.name)))
            for name, place in loading.places.items()
        },
        imported=list(reader.imported),
        unresolved=[f"{source.at(path)}: {ref}" for ref, path in reader.unresolved]
        + loading.unresolved,
        overrides=overrides,
        warnings=warnings,
        solver=solver,
        sweep=sweep,
        tune=tune,
        fit=fit,
        files=list(dict.fromkeys(reader.files)),
        subsystem_parameters=loading.parameters,
    )


def _refuse_interface(source: Source, problems: Problems) -> None:
    """A file that declares an interface is a subsystem: it is included, not run."""
    for key in ("inputs", "outputs"):
        if key in source.data:
            problems.add(
                f"this file is a subsystem (it declares {key}:): include it in a diagram as a "
                "block `type: subsystem`, `file: ...`, or load it with "
                "blocks.diagram_file.load_subsystem (`blocks check` checks it)",
                (key,),
                key=True,
            )
            return


def _solver_section(section: Any, reader: Reader, problems: Problems) -> SolverOptions | None:
    """The ``solver:`` section as SolverOptions (None when absent or wrong)."""
    if section is None:
        return None
    values: dict[str, Any] = {}
    for key in ("rtol", "atol", "max_step", "step"):
        if key in section:
            unit = " s" if key in ("max_step", "step") else ""
            value = _seconds(section, key, reader, problems, ("solver",), unit)
            if value is None:
                return None
            values[key] = value
    for key in ("method", "max_steps"):
        if key in section:
            values[key] = section[key]
    try:
        return SolverOptions(**values)
    except ParameterError as exc:
        problems.add(exc.message, ("solver",))
        return None


def _run_size(
    source: Source,
    durations: tuple[float | None, float | None],
    base_step: float,
    widths: dict[str, int],
    record_period: float | None,
    diagram: Diagram,
    problems: Problems,
) -> list[str]:
    """Weigh the run's duration (``--duration``, else the file's) against the caps and the disk."""
    option, in_file = durations
    duration = option if option is not None else in_file
    if duration is None:
        return []
    where = Mark("--duration", 0, 0) if option is not None else source.at(("duration",))
    warning = check_run_size(
        duration,
        base_step,
        where,
        problems,
        components=sum(widths.values()),
        record_period=record_period,
        members=_members(diagram),
    )
    return [warning] if warning else []


def _members(diagram: Diagram) -> int:
    """How many members the run has (1 without members; the engine reports a disagreement)."""
    try:
        return diagram.members() or 1
    except DiagramError:
        return 1


def _record_section(
    record: list | dict, reader: Reader, problems: Problems
) -> tuple[list[tuple[str, tuple]], float | None]:
    """``(signal, path)`` pairs of the ``record`` section, and its period (s) if it gives one."""
    if isinstance(record, dict):
        period = _seconds(record, "dt", reader, problems, ("record",))
        return [(s, ("record", "signals", i)) for i, s in enumerate(record["signals"])], period
    return [(s, ("record", i)) for i, s in enumerate(record)], None


def _width(diagram: Diagram, signal: str) -> int:
    return diagram.port_of(parse_endpoint(signal), output=True, inside=True).width


def _seconds(
    data: dict[str, Any],
    key: str,
    reader: Reader,
    problems: Problems,
    base: tuple = (),
    unit: str = " s",
) -> float | None:
    """A positive, finite time in seconds at ``key`` (None when absent or wrong).

    ``unit`` "" reads a positive number of no unit (a tolerance) the same way.
    """
    if key not in data:
        return None
    path = (*base, key)
    try:
        value = reader.read(data[key], path=path)
    except ValueProblem as exc:
        problems.add(exc.message and f"{key}: {exc.message}", exc.path)
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "a number of seconds" if unit else "a number"
        problems.add(f"{key} must be {kind}, got {value!r}", path)
        return None
    if not (value > 0 and math.isfinite(value)):
        problems.add(f"{key} must be positive and finite, got {value!r}{unit}", path)
        return None
    return float(value)


__all__ = ["DiagramFile", "DiagramFileError", "load_diagram", "load_text"]
