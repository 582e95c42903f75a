"""A sweep cut into chunks: :func:`plan_sweep` -> :class:`SweepPlan` of :class:`ChunkTask`.

The members of a sweep are the points of the product of its dimensions, in
this order (the member index runs fastest over the last): the **structural**
grid dimensions first, then the other grid dimensions as written, then the
sample dimension. A structural parameter is one that cannot take one value per
member — a sample time ``dt``, a width, anything the loader refuses as
``Members`` — so that every member of a chunk must share its value: each value
of it is its own group of members (and its own plan, its own compiled
program), and chunks never cross groups. Each group is a contiguous range of
members, cut into chunks of at most ``chunk`` members.

A task carries all a worker needs, the diagram file's text included, so that
workers on other machines need no shared file system and see the file as it
was planned.

>>> plan = plan_sweep("diagrams/pid_multirate.yaml", sets=["Kp={linspace: [1, 5, 8]}"],
...                   chunk=4)  # doctest: +SKIP
>>> [(t.start, t.stop) for t in plan.tasks]  # doctest: +SKIP
[(0, 4), (4, 8)]
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from blocks.diagram_file import DiagramFile, DiagramFileError, load_diagram, load_text
from blocks.diagram_file.files_read import file_digests
from blocks.diagram_file.locate import TooLarge, read_source
from blocks.diagram_file.parameters import override_value
from blocks.diagram_file.sweep_section import check_metric, metric_name_problem, swept_name_problem
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.engine.diagram import parse_endpoint
from blocks.engine.members import Members
from blocks.errors import DiagramError, NothingRecordedWarning
from blocks.sweep.metrics import default_metrics
from blocks.sweep.spec import (
    SAMPLE,
    Distribution,
    Grid,
    SpecProblem,
    SweepSpec,
    is_dimension,
    read_dimension,
)

#: Version of the plan's layout, part of its fingerprint (a store of another layout is refused).
PLAN_VERSION = 2
#: Most chunks a sweep may have: each is a task, and a marker file once written.
MAX_CHUNKS = 1_000_000


@dataclass(frozen=True, eq=False)
class ChunkTask:
    """Members ``start`` .. ``stop - 1`` of a sweep, run by :func:`blocks.sweep.chunk.run_chunk`.

    Plain data (picklable): the diagram file's text and path (for messages and
    relative ``module:function`` references), the fixed ``overrides`` (as the
    file would write them), each non-structural swept parameter's value per
    member in ``values`` (arrays of ``members`` numbers), the structural ones'
    shared values in ``structural``, the run's ``duration`` (s), the metrics
    (name -> expression), the kept signals with their ``widths`` and the number
    of kept ``rows`` (every ``decimate``-th row), the ``engine`` and
    ``threads`` of the members run (as :class:`~blocks.engine.simulator.Simulator` takes them),
    and the digests of the ``files`` the diagram reads (tables, FMUs, modules).
    """

    index: int
    start: int
    stop: int
    diagram_text: str
    diagram_path: str
    overrides: dict[str, Any]
    values: dict[str, np.ndarray]
    structural: dict[str, float]
    duration: float
    metrics: dict[str, str]
    keep: tuple[str, ...] = ()
    widths: dict[str, int] = field(default_factory=dict)
    rows: int = 0
    decimate: int = 1
    engine: str = "auto"
    threads: int | None = None
    #: The digest of each file the diagram reads, as planned (the chunk refuses other versions).
    files: dict[str, str] = field(default_factory=dict)

    @property
    def members(self) -> int:
        """How many members the chunk runs (``stop - start``)."""
        return self.stop - self.start


@dataclass(frozen=True)
class Chunking:
    """How a sweep's ``members`` are cut into chunks: structural groups of ``group``
    consecutive members (one group when nothing is structural), each cut into chunks of
    ``chunk`` members (the group's last one shorter). Chunk boundaries are arithmetic:
    nothing here grows with the member count."""

    members: int
    group: int
    chunk: int

    @property
    def per_group(self) -> int:
        return -(-self.group // self.chunk)

    @property
    def count(self) -> int:
        """How many chunks the sweep has."""
        return (self.members // self.group) * self.per_group if self.members else 0

    @property
    def largest(self) -> int:
        """Members of the longest chunk."""
        return min(self.chunk, self.group)

    def bounds(self, index: int) -> tuple[int, int]:
        """Members ``(start, stop)`` of chunk ``index``."""
        if not 0 <= index < self.count:
            raise IndexError(f"chunk {index} of a sweep of {self.count} chunks")
        group, within = divmod(index, self.per_group)
        start = group * self.group + within * self.chunk
        return start, min(start + self.chunk, (group + 1) * self.group)

    def describe(self) -> dict[str, int]:
        return {"members": self.members, "group": self.group, "chunk": self.chunk}


class _Tasks(Sequence["ChunkTask"]):
    """The chunk tasks of a plan, each made when it is asked for (O(chunk) memory)."""

    def __init__(self, plan: SweepPlan) -> None:
        self._plan = plan

    def __len__(self) -> int:
        return self._plan.chunking.count

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        if index < 0:
            index += len(self)
        return self._plan.task(index)


@dataclass(eq=False)
class SweepPlan:
    """A sweep planned: its chunk tasks and what the results' store needs to know.

    ``tasks[i].index == i``; the tasks cover members 0 .. ``members - 1`` once, in
    order, each made when asked for from the dimensions' definitions (a plan of
    10^8 members holds no array of them; :meth:`values_between` gives any
    range). ``dimensions`` lists ``(name, size)`` in member order, outermost
    first (the sample dimension, if any, is ``"sample"``, last), so that the
    member index is ``np.ravel_multi_index`` of the dimension indices; ``grids``
    are the grid dimensions in that order; ``sampled`` names the parameters
    drawn in the sample dimension; ``structural`` the parameters that split
    the sweep into groups; ``chunking`` the chunks' boundaries. ``t`` (s) and
    ``widths`` describe the kept signals (every ``spec.decimate``-th row).
    ``fingerprint`` identifies the sweep (the diagram's text and the contents of
    every file it reads, the overrides, the duration, the dimensions, metrics,
    kept signals and chunks), not the engine; ``files`` gives those files'
    digests. ``template`` is what every task shares.
    """

    members: int
    spec: SweepSpec
    grids: list[Grid]
    dimensions: list[tuple[str, int]]
    sampled: list[str]
    structural: list[str]
    chunking: Chunking
    t: np.ndarray
    widths: dict[str, int]
    fingerprint: str
    diagram_path: str
    duration: float
    template: dict[str, Any]
    files: dict[str, str] = field(default_factory=dict)
    #: Whether the metrics are :func:`~blocks.sweep.metrics.default_metrics` (none was given).
    default_metrics: bool = False

    @property
    def metrics(self) -> list[str]:
        """The metric names, in the order the sweep gives them."""
        return [name for name, _ in self.spec.metrics]

    @property
    def metric_paths(self) -> dict[str, str]:
        """How each metric is computed: ``"online"`` (reduced as the rows come, no signal
        kept) or ``"stored: "`` and why (its signals kept whole in each chunk); see
        :mod:`blocks.sweep.chunk_rows`."""
        from blocks.sweep.chunk_rows import metric_paths
        from blocks.sweep.metrics import parse_metric

        return metric_paths({name: parse_metric(text) for name, text in self.spec.metrics})

    @property
    def tasks(self) -> Sequence[ChunkTask]:
        """The chunk tasks, by index (each made when asked for)."""
        return _Tasks(self)

    @property
    def coordinates(self) -> dict[str, np.ndarray]:
        """Each swept parameter's value per member, for all members (made here: for sweeps
        of a size to hold; the planner and the store use :meth:`values_between`)."""
        return self.values_between(0, self.members)

    def values_between(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """Each swept parameter's value for members ``start`` .. ``stop - 1``."""
        sizes = [size for _, size in self.dimensions]
        members = np.arange(start, stop)
        index = np.unravel_index(members, sizes) if sizes else ()
        values = {grid.name: grid.at(index[axis]) for axis, grid in enumerate(self.grids)}
        if self.sampled:
            values |= _sample_values(self.spec, sizes[-1], start, stop)
        return values

    def task(self, index: int) -> ChunkTask:
        """Chunk ``index``'s task."""
        start, stop = self.chunking.bounds(index)
        values = self.values_between(start, stop)
        shared = {name: float(values[name][0]) for name in self.structural}
        return ChunkTask(
            index=index,
            start=start,
            stop=stop,
            values={n: v for n, v in values.items() if n not in shared},
            structural=shared,
            **self.template,
        )

    def describe(self) -> dict[str, Any]:
        """The plan as JSON-ready data (what a store records of it)."""
        return {
            "version": PLAN_VERSION,
            "fingerprint": self.fingerprint,
            "diagram": self.diagram_path,
            "duration": self.duration,
            "members": self.members,
            "dimensions": [[name, size] for name, size in self.dimensions],
            "sampled": list(self.sampled),
            "structural": list(self.structural),
            "chunking": self.chunking.describe(),
            "metrics": dict(self.spec.metrics),
            "metric_paths": self.metric_paths,
            "keep": dict(self.widths),
            "files": dict(self.files),
            "sweep": self.spec.describe(),
        }


def _sample_values(spec: SweepSpec, n: int, start: int, stop: int) -> dict[str, np.ndarray]:
    """The sampled parameters' values for members ``start`` .. ``stop - 1``: the sample
    dimension is the last, so member m has sample point m % n (rows drawn for these alone)."""
    first, count = start % n, stop - start
    if count >= n:
        rows = spec.draw_rows(0, n)
        return {name: np.resize(np.roll(v, -first), count) for name, v in rows.items()}
    if first + count <= n:
        return spec.draw_rows(first, count)
    head, tail = spec.draw_rows(first, n - first), spec.draw_rows(0, first + count - n)
    return {name: np.concatenate([head[name], tail[name]]) for name in head}


def plan_sweep(
    diagram_path: str | Path,
    overrides: Mapping[str, Any] | None = None,
    sets: Sequence[str] | Mapping[str, Any] | None = None,
    chunk: int | None = None,
    duration: float | None = None,
    *,
    metrics: Sequence[str] | Mapping[str, str] | None = None,
    engine: str = "auto",
    threads: int | None = None,
) -> SweepPlan:
    """Plan the sweep of the diagram file at ``diagram_path`` (YAML); DiagramFileError if wrong.

    The sweep is the file's ``sweep:`` section changed by ``sets``: the
    command line's ``--set`` items (``"NAME=VALUE"`` texts, or a mapping
    NAME -> VALUE text or YAML data). A value that is a mapping with one of the
    keys linspace, logspace, values, uniform, normal is a swept dimension (it
    replaces the file's dimension of that name); any other value fixes the
    parameter, as ``blocks run --set`` does (and removes its dimension).
    ``overrides`` are fixed values as :func:`~blocks.diagram_file.load_diagram`
    takes them (not ``Members``). ``chunk`` (members per chunk) replaces the
    file's ``chunk``, ``duration`` (s) the file's. ``metrics`` are the command
    line's ``--metric`` items (``"NAME=EXPR"`` texts, or a mapping NAME ->
    EXPR), checked as the file's are; each adds a metric or replaces the
    file's of its name. A sweep that then measures and keeps nothing measures
    :func:`~blocks.sweep.metrics.default_metrics` of the signals the file's
    plots draw, or else of those it records (``SweepPlan.default_metrics``
    says so). ``engine`` and ``threads`` go
    to each chunk's members run (not part of the fingerprint: every engine
    gives the same results).

    Every mistake is located (``FILE:LINE:COLUMN`` or ``--set NAME=VALUE``).
    Planning loads the diagram a few times (once, and once more per swept
    parameter when some is structural, and per structural group when signals
    are kept); it runs nothing.
    """
    path = Path(diagram_path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise DiagramError("a sweep runs a YAML diagram file", location=str(path))
    fixed, dimension_sets = _split_sets(sets)
    fixed_overrides: dict[str, Any] = dict(overrides or {})
    for name, value in fixed_overrides.items():
        if isinstance(value, Members):
            raise DiagramError(
                f"override {name}: a sweep takes fixed overrides; sweep it with a dimension "
                "({values: [...]}) instead of Members"
            )
    fixed_overrides.update(fixed)
    file = load_diagram(path, overrides=fixed_overrides, duration=duration)
    text = path.read_text(encoding="utf-8")
    run_duration = file.duration
    if run_duration is None:
        raise DiagramError(
            "the sweep needs a duration: give duration: in the file or --duration",
            location=str(path),
        )
    spec = (file.sweep or SweepSpec()).without(list(fixed_overrides))
    spec = spec.with_dimensions(_set_dimensions(dimension_sets, file, text))
    spec = _replace(spec, metrics=_with_metrics(spec.metrics, _metric_items(metrics), file, text))
    defaulted = not spec.metrics and not spec.keep
    if defaulted:
        spec = _replace(spec, metrics=default_metrics(_shown_components(file)))
    if chunk is not None:
        if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
            raise DiagramError(
                f"chunk: give a whole number of members of at least 1, got {chunk!r}"
            )
        spec = _replace(spec, chunk=chunk)
    _check_whole(spec, path, defaulted)

    structural = _structural(spec, text, file, fixed_overrides)
    grids = [g for g in spec.grids if g.name in structural]
    grids += [g for g in spec.grids if g.name not in structural]
    dimensions = [(g.name, g.size) for g in grids]
    if spec.distributions:
        dimensions.append((SAMPLE, spec.sample_count or 1))
    members = math.prod(size for _, size in dimensions)
    sample_size = spec.sample_count if spec.distributions and spec.sample_count else 1
    group = math.prod(g.size for g in grids if g.name not in structural) * sample_size
    chunking = Chunking(members, group, spec.chunk)
    _check_chunks(chunking, spec, path)
    plan = SweepPlan(
        members=members,
        spec=spec,
        grids=grids,
        dimensions=dimensions,
        sampled=[d.name for d in spec.distributions],
        structural=[g.name for g in grids if g.name in structural],
        chunking=chunking,
        t=np.zeros(0),
        widths={},
        fingerprint="",
        diagram_path=str(path),
        duration=run_duration,
        template={},
        default_metrics=defaulted,
    )
    plan.widths, plan.t = _kept(spec, text, file, fixed_overrides, plan)
    plan.files = file_digests(file.files)
    plan.fingerprint = _fingerprint(
        text, file, run_duration, spec, dimensions, structural, plan.files
    )
    plan.template = {
        "diagram_text": text,
        "diagram_path": str(path),
        "overrides": dict(file.overrides),
        "duration": run_duration,
        "metrics": dict(spec.metrics),
        "keep": tuple(plan.widths),
        "widths": dict(plan.widths),
        "rows": len(plan.t),
        "decimate": spec.decimate,
        "engine": engine,
        "threads": threads,
        "files": plan.files,
    }
    return plan


def _replace(spec: SweepSpec, **changes: Any) -> SweepSpec:
    from dataclasses import replace

    return replace(spec, **changes)


def _split_sets(
    sets: Sequence[str] | Mapping[str, Any] | None,
) -> tuple[dict[str, Any], dict[str, tuple[Any, str]]]:
    """The ``--set`` items as fixed overrides and as dimensions (YAML data, the item's text)."""
    if sets is None:
        return {}, {}
    items: list[tuple[str, Any, str]] = []
    if isinstance(sets, Mapping):
        items = [(str(k), v, f"--set {k}={v}") for k, v in sets.items()]
    else:
        for item in sets:
            name, equals, value = str(item).partition("=")
            name = name.strip()
            if not equals or not name:
                raise DiagramError(
                    "write NAME=VALUE or BLOCK.PARAM=VALUE", location=f"--set {item}"
                )
            items.append((name, value, f"--set {item}"))
    fixed: dict[str, Any] = {}
    dimensions: dict[str, tuple[Any, str]] = {}
    for name, value, where in items:
        try:
            data = override_value(value, where) if isinstance(value, str) else value
        except TooLarge:
            raise
        except DiagramError as exc:
            raise DiagramError(exc.message, location=where) from exc
        if is_dimension(data):
            dimensions[name] = (data, where)
        else:
            fixed[name] = value
    return fixed, dimensions


def _set_dimensions(
    sets: Mapping[str, tuple[Any, str]], file: DiagramFile, text: str
) -> list[Grid | Distribution]:
    """The dimensions given by ``--set``, checked as the file's are; DiagramFileError if wrong."""
    if not sets:
        return []
    source, _ = read_source(text, file.path)
    reader = Reader(env=dict(file.parameters))
    errors: list[DiagramError] = []
    found: list[Grid | Distribution] = []
    for name, (data, where) in sets.items():
        message = swept_name_problem(name, source.data or {}, file.diagram)
        if message:
            errors.append(DiagramError(message, location=where))
            continue

        def number(raw: Any, sub: tuple) -> float:
            try:
                value = reader.read(raw, path=sub)
            except ValueProblem as exc:
                raise SpecProblem(exc.message, sub) from exc
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise SpecProblem(f"give a finite number, got {value!r}", sub)
            if not math.isfinite(value):
                raise SpecProblem(f"give a finite number, got {value!r}", sub)
            return float(value)

        try:
            found.append(read_dimension(name, data, number, where))
        except SpecProblem as exc:
            errors.append(DiagramError(f"sweep {name}: {exc.message}", location=where))
    if errors:
        raise DiagramFileError(errors)
    return found


def _metric_items(
    metrics: Sequence[str] | Mapping[str, str] | None,
) -> list[tuple[str, str, str]]:
    """The ``--metric`` items as ``(name, expression text, where)``; DiagramFileError names
    every item that is not ``NAME=EXPR``."""
    if metrics is None:
        return []
    if isinstance(metrics, Mapping):
        return [(str(k), str(v), f"--metric {k}={v}") for k, v in metrics.items()]
    items, errors = [], []
    for item in metrics:
        name, equals, text = str(item).partition("=")
        if not equals or not name.strip() or not text.strip():
            message = "write NAME=EXPR, e.g. F_max='max(abs(arm.F[0]))'"
            errors.append(DiagramError(message, location=f"--metric {item}"))
        items.append((name.strip(), text.strip(), f"--metric {item}"))
    if errors:
        raise DiagramFileError(errors)
    return items


def _with_metrics(
    given: Sequence[tuple[str, str]],
    items: list[tuple[str, str, str]],
    file: DiagramFile,
    text: str,
) -> tuple[tuple[str, str], ...]:
    """The file's metrics with the ``--metric`` items added (each replacing the file's of its
    name), checked as the file's are; DiagramFileError if one is wrong."""
    if not items:
        return tuple(given)
    source, _ = read_source(text, file.path)
    declared = set((source.data or {}).get("blocks") or {})
    reader = Reader(env=dict(file.parameters))
    metrics = dict(given)
    errors: list[DiagramError] = []
    for name, expression_text, where in items:
        message = metric_name_problem(name)
        if message:
            errors.append(DiagramError(message, location=where))
            continue
        expression, found = check_metric(name, expression_text, reader, file.diagram, declared)
        errors += [DiagramError(message, location=where) for message, _ in found if message]
        if expression is not None and not found:
            metrics[name] = expression
    if errors:
        raise DiagramFileError(errors)
    return tuple(metrics.items())


def _check_whole(spec: SweepSpec, path: Path, defaulted: bool = False) -> None:
    """Refuse a sweep that measures nothing, or is too big; at the dimension concerned."""
    errors = [
        DiagramError(message, location=(dimension.where if dimension else str(path)))
        for message, dimension in spec.problems()
    ]
    if not spec.metrics and not spec.keep:
        recorded = " (and the file records no signal to measure by default)" if defaulted else ""
        errors.append(
            DiagramError(
                "the sweep computes nothing: give --metric NAME=EXPR, or in the file sweep: "
                f"metrics: (one number per member) or keep: (signals kept in full){recorded}",
                location=str(path),
            )
        )
    names = set(spec.names)
    dimensions = {d.name: d.where for d in (*spec.grids, *spec.distributions)}
    for name, _ in spec.metrics:
        message = metric_name_problem(name, names)
        if message:
            errors.append(DiagramError(message, location=dimensions.get(name) or str(path)))
    for signal in spec.keep:
        if signal in names:
            errors.append(DiagramError(f"keep: {signal} is also a swept parameter's name"))
    if errors:
        raise DiagramFileError(errors)


def _check_chunks(chunking: Chunking, spec: SweepSpec, path: Path) -> None:
    """Refuse more chunks than :data:`MAX_CHUNKS` (a marker file each, a task each)."""
    if chunking.count > MAX_CHUNKS:
        raise DiagramError(
            f"the sweep has {chunking.count} chunks of at most {chunking.largest} members, "
            f"more than {MAX_CHUNKS}: give larger chunks (chunk: in the file, or --chunk)",
            location=str(path),
        )


def _load(text: str, file: DiagramFile, overrides: Mapping[str, Any]) -> DiagramFile:
    """The diagram of ``text`` with ``overrides`` (warnings of a members load are not news)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NothingRecordedWarning)
        return load_text(
            text,
            file.path,
            overrides=overrides,
            duration=file.duration,
            folder=Path(file.path).parent,
        )


def _loads(text: str, file: DiagramFile, overrides: Mapping[str, Any]) -> bool:
    try:
        _load(text, file, overrides)
    except DiagramError:
        return False
    return True


def _structural(
    spec: SweepSpec, text: str, file: DiagramFile, fixed: Mapping[str, Any]
) -> set[str]:
    """The swept parameters the loader refuses per member (``Members``) but takes as one value."""
    if not spec.names:
        return set()
    pairs = {g.name: tuple(float(v) for v in g.at(np.array([0, g.size - 1]))) for g in spec.grids}
    drawn = spec.draw_rows(0, min(2, spec.sample_count or 1))  # two points of the sample
    pairs |= {name: (float(v[0]), float(v[-1])) for name, v in drawn.items()}
    every = dict(fixed) | {name: Members([a, b]) for name, (a, b) in pairs.items()}
    if _loads(text, file, every):
        return set()
    structural = set()
    for name, (a, b) in pairs.items():
        base = dict(fixed)
        if _loads(text, file, base | {name: Members([a, b])}):
            continue
        if _loads(text, file, base | {name: Members([b, b])}):
            continue  # a's value fails: those members will say so
        if _loads(text, file, base | {name: b}) or _loads(text, file, base | {name: a}):
            structural.add(name)
    for d in spec.distributions:
        if d.name in structural:
            raise DiagramError(
                f"sweep {d.name}: {d.name} cannot take one value per member (it changes the "
                "diagram's structure: a sample time, a width), so each of its values is a "
                "separate run: give it a grid ({values: [...]}, {linspace: ...}), not a "
                f"{d.kind} draw",
                location=d.where or None,
            )
    return structural


def _kept(
    spec: SweepSpec,
    text: str,
    file: DiagramFile,
    fixed: Mapping[str, Any],
    plan: SweepPlan,
) -> tuple[dict[str, int], np.ndarray]:
    """The kept signals' widths and the kept rows' times (one time base for the whole sweep).

    Taken from the first structural group, and compared with the last one's.
    """
    if not spec.keep:
        return {}, np.zeros(0)
    from blocks.engine.simulator import Simulator

    seen: dict[tuple, tuple[dict[str, int], np.ndarray]] = {}
    # The first group and the last (loads cost): a chunk whose rows differ says so per member.
    for first in sorted({0, max(0, plan.members - plan.chunking.group)}):
        member = plan.values_between(first, first + 1)
        values = {name: float(member[name][0]) for name in plan.structural}
        try:
            loaded = _load(text, file, dict(fixed) | values)
        except DiagramError:
            continue  # its members will fail, each saying why
        widths = {s: _width(loaded, s) for s in spec.keep}
        sim = Simulator(loaded.diagram, base_step=loaded.base_step, solver=loaded.solver)
        ticks = sim.ticks_for(file.duration or 0.0)
        t = (np.arange(ticks) * sim.base_step)[:: spec.decimate]
        seen[tuple(values.items())] = (widths, t)
    if not seen:
        return {s: _width(file, s) for s in spec.keep}, np.zeros(0)
    shapes = list(seen.values())
    for values, (widths, t) in seen.items():
        if widths != shapes[0][0] or not np.array_equal(t, shapes[0][1]):
            said = ", ".join(f"{k} = {v:g}" for k, v in values)
            raise DiagramError(
                f"keep: with {said} the kept signals have another time base or width than "
                f"with the first values of {', '.join(sorted(plan.structural))}; a sweep keeps "
                "signals of one shape: keep nothing (metrics only), or sweep them separately"
            )
    return shapes[0]


def _shown_components(file: DiagramFile) -> list[tuple[str, int, int]]:
    """The components the file's plots draw, else every component it records:
    ``(block.port, index, width)``, in the file's order."""
    plotted = [
        (signal["name"], signal["component"])
        for plot in file.plots
        for axes in plot["axes"]
        for signal in axes["signals"]
    ]
    if not plotted:
        plotted = [(s, i) for s in file.recorded for i in range(_width(file, s))]
    return [(signal, int(i or 0), _width(file, signal)) for signal, i in plotted]


def _width(file: DiagramFile, signal: str) -> int:
    end = parse_endpoint(signal)  # the block may be scoped, or a subsystem's (controller.Fa)
    return file.diagram.port_of(end, output=True, inside=True).width


def _fingerprint(
    text: str,
    file: DiagramFile,
    duration: float,
    spec: SweepSpec,
    dimensions: list[tuple[str, int]],
    structural: set[str],
    files: Mapping[str, str],
) -> str:
    description = {
        "version": PLAN_VERSION,
        "diagram_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "files": dict(files),
        "overrides": file.overrides,
        "duration": duration,
        "sweep": spec.describe(),
        "dimensions": dimensions,
        "structural": sorted(structural),
    }
    data = json.dumps(description, sort_keys=True, default=repr)
    return hashlib.sha256(data.encode()).hexdigest()


__all__ = ["ChunkTask", "SweepPlan", "plan_sweep"]
