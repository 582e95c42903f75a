"""Subsystem blocks of a diagram file: blocks and wires of their own, used as one block.

A block of ``type: subsystem`` is a file of its own (``file: components/x.yaml``, relative
to the including file) or inline (``blocks:`` and ``connections:`` under the block). Its
interface is declared (``inputs:``, ``outputs:``: each wired to inner ports, with a width
and a unit where known). A subsystem file declares ``parameters:`` with defaults, like a
mask; the including block passes values (``parameters: {Kp: Kp, lam: 15}``) evaluated in
its own scope. An inline subsystem sees the parameters of the body around it, and may
declare parameters of its own. Each body is read as a file is (every mistake at its line,
in its own file, followed by the chain of including blocks), into a
:class:`~blocks.engine.subsystem.Subsystem` that the loader flattens
(docs/yaml-reference.md, "Subsystems").

Where a subsystem file may come from: a ``file:`` is looked up beside the including file,
then in each folder of the search path (``load_diagram(..., search_path=...)`` and
``$BLOCKS_SUBSYSTEM_PATH``); it must lie inside the top-level diagram's folder or a folder
of the search path (after symbolic links are followed), so that a diagram file from
elsewhere reads nothing outside what the user gave.
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from blocks.diagram_file.annotations import parse_annotation
from blocks.diagram_file.hints import similar
from blocks.diagram_file.limits import MAX_BLOCKS
from blocks.diagram_file.locate import Region, Source, read_source
from blocks.diagram_file.parameters import (
    FAILED,
    Override,
    apply_overrides,
    evaluate_parameters,
)
from blocks.diagram_file.problems import Problems
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.diagram_file.wiring import Place, check_unconnected, connect_all, endpoint_ok
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.scoped_names import join, split_last
from blocks.engine.subsystem import MAX_DEPTH, Subsystem
from blocks.errors import DiagramError

#: The environment variable of the subsystem search path (folders, ``os.pathsep`` apart).
SEARCH_PATH_VARIABLE = "BLOCKS_SUBSYSTEM_PATH"
#: The keys of a diagram file that say how to run it: a subsystem file has none of them.
RUN_KEYS = ("base_step", "duration", "solver", "record", "plots", "sweep")
#: How an interface port's width is read: one whole number (an expression may give it).
WIDTH = parse_annotation("int")
#: Subsystem files kept read (their text parsed and checked), by path and version.
_CACHED_FILES = 32


@dataclass
class Loading:
    """What the bodies of one load share: where subsystem files may come from, and what
    the whole load collects (files read, code imported, warnings, where each flat block
    is written, the subsystems' parameters by scoped name)."""

    roots: tuple[Path, ...]
    search: tuple[Path, ...]
    files: list[str]
    imported: list[str]
    places: dict[str, Place] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    unresolved: list[str] = field(default_factory=list)
    parameters: dict[str, Any] = field(default_factory=dict)
    blocks: int = 0
    #: Whether the cap of blocks was passed (said once).
    too_many: bool = False
    #: Files whose own mistakes (YAML, schema) are reported already: once per load.
    reported: set[Path] = field(default_factory=set)
    #: Warnings given already, without their chain: once per file position, not per instance.
    seen: set[str] = field(default_factory=set)

    def warn(self, where: Any, message: str, context: str) -> None:
        """Add ``WHERE: warning: MESSAGE`` (with the chain of subsystems), once per place."""
        bare = f"{where}: warning: {message}"
        if bare not in self.seen:
            self.seen.add(bare)
            self.warnings.append(bare + context)


@dataclass(frozen=True)
class Scope:
    """One body being read: the top of the file (``path`` ``""``) or a subsystem instance.

    ``stack`` holds the files being read, outermost first, as (resolved path, name in
    messages): an include cycle is a file already on it. ``inner`` holds the ``--set``
    overrides meant for the bodies of this body's subsystems, by subsystem block.
    """

    path: str
    problems: Problems
    reader: Reader
    loading: Loading
    stack: tuple[tuple[Path, str], ...] = ()
    depth: int = 0
    inner: Mapping[str, list[Override]] = field(default_factory=dict)
    chain: tuple[str, ...] = ()


def search_folders(search_path: Sequence[str | os.PathLike[str]] | None) -> tuple[Path, ...]:
    """The search path's folders: those given, then those of ``$BLOCKS_SUBSYSTEM_PATH``."""
    given = [Path(p) for p in search_path or ()]
    variable = os.environ.get(SEARCH_PATH_VARIABLE, "")
    given += [Path(p) for p in variable.split(os.pathsep) if p]
    return tuple(dict.fromkeys(p.resolve() for p in given))


def build_subsystem(name: str, spec: dict[str, Any], scope: Scope) -> Subsystem | None:
    """The subsystem that block ``name`` of ``scope``'s body declares (None: reported)."""
    problems, full = scope.problems, join(scope.path, name)
    errors_before = len(problems.errors)  # a subsystem with a mistake is not built
    if scope.depth + 1 > MAX_DEPTH:
        problems.add(
            f"subsystem {name!r}: subsystems nest more than {MAX_DEPTH} deep here, the cap "
            "(an inline subsystem in an inline subsystem ..., or files that include each other)",
            ("blocks", name),
            key=True,
            block=full,
        )
        return None
    chain = (f"subsystem {name!r} of {problems.source.key_at(('blocks', name))}", *scope.chain)
    context = f" (in {', in '.join(chain)})"
    overrides = list(scope.inner.get(name, ()))
    if "file" in spec:
        found = _locate_file(name, spec["file"], scope)
        source = _read_file(name, found, scope, context) if found is not None else None
        if source is None:
            return None
        if overrides:
            source = source.copy()  # the file's text is shared with its other instances
        region: Source | Region = source
        inner = problems.scoped(source, context)
        nested = apply_overrides(source, overrides, inner)
        reader = Reader(
            env={},
            folder=found[0].parent,
            resolve_code=scope.reader.resolve_code,
            hints=problems.hints,
            files=scope.loading.files,
            imported=scope.loading.imported,
        )
        scope.loading.files.append(str(found[0]))
        given = _passed_values(name, spec, source, found[1], scope)
        label = str(source.data.get("name") or found[0].stem)
        stack = (*scope.stack, found)

        def missing(parameter: str) -> None:
            declared_at = source.key_at(("parameters", parameter))
            problems.add(
                f"subsystem {name!r}: {found[1]} needs the parameter {parameter!r} (declared "
                f"without a default at {declared_at}); pass it in `parameters:`",
                ("blocks", name),
                key=True,
                block=full,
            )

        values = evaluate_parameters(source, reader, inner, given=given, missing=missing)
    else:
        region = problems.source.inside(("blocks", name))
        inner = problems.scoped(region, context)
        nested = apply_overrides(region, overrides, inner)
        outer = scope.reader
        reader = Reader(
            env=dict(outer.env),
            folder=outer.folder,
            resolve_code=outer.resolve_code,
            hints=problems.hints,
            failed=set(outer.failed),
            shadowed=set(outer.shadowed),
            files=scope.loading.files,
            imported=scope.loading.imported,
        )
        label = "subsystem"
        stack = scope.stack
        values = evaluate_parameters(region, reader, inner)
    scope.loading.blocks += len(region.data.get("blocks") or {})
    if scope.loading.blocks > MAX_BLOCKS:
        if not scope.loading.too_many:
            scope.loading.too_many = True
            problems.add(
                f"subsystem {name!r}: the subsystems expand the diagram to more than "
                f"{MAX_BLOCKS} blocks, the cap",
                ("blocks", name),
                key=True,
                block=full,
            )
        return None
    body = Scope(full, inner, reader, scope.loading, stack, scope.depth + 1, nested, chain)
    diagram = Diagram(label)
    interface = read_body(region, diagram, body)
    if "file" not in spec:
        scope.reader.used |= reader.used - set(values)
    _finish(region, reader, values, body, context)
    if interface is None or len(problems.errors) > errors_before:
        return None
    inputs, outputs, units = interface
    try:
        return Subsystem(
            diagram, inputs=inputs, outputs=outputs, units=units, label=label, parameters=values
        )
    except DiagramError as exc:
        problems.add(f"subsystem {name!r}: {exc.message}", ("blocks", name), key=True, block=full)
        return None


def read_body(
    region: Source | Region, diagram: Diagram, scope: Scope
) -> tuple[dict[str, list[str]], dict[str, str], dict[str, str]] | None:
    """Build a subsystem's blocks and wires into ``diagram``, check its interface; the
    interface as :class:`Subsystem` takes it, or None when it has mistakes."""
    from blocks.diagram_file.build_blocks import build_blocks  # it builds subsystems with this

    data = region.data
    blocks = data.get("blocks") or {}
    problems = scope.problems
    errors_before = len(problems.errors)
    build_blocks(blocks, scope.reader, diagram, problems, scope)
    declared = set(blocks)
    connect_all(data.get("connections", []), diagram, declared, problems)
    interface = _interface(data, diagram, declared, scope)
    if interface is None or len(problems.errors) > errors_before:
        return None
    inputs = interface[0]
    driven = {Endpoint(*split_last(end)) for ends in inputs.values() for end in ends}
    if set(blocks) <= set(diagram.blocks):
        check_unconnected(diagram, problems, driven)
    return interface


def _interface(
    data: Mapping[str, Any], diagram: Diagram, declared: set[str], scope: Scope
) -> tuple[dict[str, list[str]], dict[str, str], dict[str, str]] | None:
    """The ``inputs:`` and ``outputs:`` of a body, each inner port checked where it is
    written (it exists, it is not driven twice, its width is the one declared)."""
    problems, ok = scope.problems, True  # ok: every port of the interface is right
    inputs: dict[str, list[str]] = {}
    outputs: dict[str, str] = {}
    units: dict[str, str] = {}
    driven_by: dict[str, str] = {}
    for kind in ("inputs", "outputs"):
        for port, raw in (data.get(kind) or {}).items():
            base = (kind, port)
            long = isinstance(raw, dict)
            given = raw.get("to" if kind == "inputs" else "from") if long else raw
            at = (*base, "to" if kind == "inputs" else "from") if long else base
            ends = (
                [(given, at)]
                if isinstance(given, str)
                else [(e, (*at, i)) for i, e in enumerate(given)]
            )
            if long and "unit" in raw:
                units[port] = str(raw["unit"])
            widths, right = [], True
            for text, path in ends:
                text = text.strip()
                where = problems.source.within(path, 0)
                if not endpoint_ok(
                    text, diagram, declared, problems, where, output=kind == "outputs"
                ):
                    right = False
                    continue
                end = Endpoint(*split_last(text))
                widths.append((text, diagram.port_of(end, output=kind == "outputs").width))
                if kind == "outputs":
                    continue
                driver = diagram.driver(end)
                if driver is not None or text in driven_by:
                    by = f"by {driver}" if driver is not None else f"by input {driven_by[text]!r}"
                    problems.add(
                        f"subsystem input {port!r}: {text} is driven {by} already (an input is "
                        "driven by one wire)",
                        where,
                        block=end.block,
                        port=end.port,
                    )
                    right = False
                driven_by[text] = port
            ok = ok and right
            if not right or not widths:
                continue
            if len({w for _, w in widths}) > 1:
                listing = ", ".join(f"{t} (width {w})" for t, w in widths)
                problems.add(
                    f"subsystem input {port!r} drives inner inputs of different widths: {listing}",
                    base,
                    key=True,
                )
                ok = False
                continue
            if long and "width" in raw:
                ok = _width_agrees(kind, port, raw["width"], widths[0], scope) and ok
            if kind == "inputs":
                inputs[port] = [t for t, _ in ends]
            else:
                outputs[port] = given.strip()
    return (inputs, outputs, units) if ok else None


def _width_agrees(kind: str, port: str, raw: Any, inner: tuple[str, int], scope: Scope) -> bool:
    """Whether the width declared for an interface port (a number or an expression) is
    the inner port's; reports it at the width otherwise."""
    path = (kind, port, "width")
    try:
        width = scope.reader.read(raw, WIDTH, path)
    except ValueProblem as exc:
        scope.problems.add(
            exc.message and f"subsystem {kind[:-1]} {port!r}: width: {exc.message}", path
        )
        return False
    text, actual = inner
    if isinstance(width, bool) or not isinstance(width, int) or width < 1:
        scope.problems.add(f"a width is a whole number of at least 1, got {width!r}", path)
        return False
    if width != actual:
        scope.problems.add(
            f"subsystem {kind[:-1]} {port!r} is declared of width {width}, but {text} has width "
            f"{actual}",
            path,
        )
        return False
    return True


def _passed_values(
    name: str, spec: Mapping[str, Any], source: Source, shown: str, scope: Scope
) -> dict[str, Any]:
    """The values block ``name`` passes to its subsystem file, evaluated in the including
    body; a name the file does not declare is reported at the block, naming the file."""
    declared = source.data.get("parameters") or {}
    given: dict[str, Any] = {}
    for key, raw in (spec.get("parameters") or {}).items():
        path = ("blocks", name, "parameters", key)
        if key not in declared:
            close = similar(key, [str(k) for k in declared], n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            scope.problems.add(
                f"subsystem {name!r}: {shown} has no parameter {key!r}{hint} (its parameters: "
                f"{', '.join(declared) or '(none)'})",
                path,
                key=True,
                block=join(scope.path, name),
            )
            continue
        try:
            given[key] = scope.reader.read(raw, path=path)
        except ValueProblem as exc:
            scope.problems.add(
                exc.message and f"subsystem {name!r} parameter {key!r}: {exc.message}", exc.path
            )
            given[key] = FAILED
    return given


def _finish(
    region: Source | Region, reader: Reader, values: Mapping[str, Any], scope: Scope, context: str
) -> None:
    """What a body leaves the whole load: its warnings, its unimported code, its parameters."""
    loading = scope.loading
    for parameter in values:
        if parameter not in reader.used:
            where = region.key_at(("parameters", parameter))
            loading.warn(where, f"parameter {parameter!r} is never used", context)
    for note, path in reader.notes:
        loading.warn(region.at(path), note, context)
    loading.unresolved += [f"{region.at(path)}: {ref}" for ref, path in reader.unresolved]
    loading.parameters.update({join(scope.path, k): v for k, v in values.items()})


def _locate_file(name: str, text: str, scope: Scope) -> tuple[Path, str] | None:
    """The subsystem file that ``file: text`` of block ``name`` names, and its name in
    messages; None when it cannot be read (reported at the ``file:`` value)."""
    problems, path = scope.problems, ("blocks", name, "file")
    if Path(text).is_absolute():
        problems.add(
            f"subsystem {name!r}: {text!r} is an absolute path; give the file relative to the "
            "including file (or to a folder of the search path)",
            path,
        )
        return None
    here = scope.reader.folder if scope.reader.folder is not None else Path()
    shown_here = os.path.normpath(os.path.join(os.path.dirname(problems.source.file), text))
    candidates = [(here / text, shown_here)]
    candidates += [(folder / text, str(folder / text)) for folder in scope.loading.search]
    existing = [(c.resolve(), shown) for c, shown in candidates if c.resolve().exists()]
    if not existing:
        looked = ", ".join(str(c.parent.resolve()) for c, _ in candidates)
        problems.add(
            f"subsystem {name!r}: no such subsystem file {text!r} (looked in {looked})", path
        )
        return None
    resolved, shown = existing[0]
    if not resolved.is_file():
        problems.add(f"subsystem {name!r}: {shown} is not a file", path)
        return None
    roots = scope.loading.roots + scope.loading.search
    if not any(resolved.is_relative_to(root) for root in roots):
        problems.add(
            f"subsystem {name!r}: {text!r} leads out of the diagram's folder (to {resolved}); "
            f"a subsystem file comes from the folder of the diagram, {scope.loading.roots[0]}, "
            f"or a folder of the search path (${SEARCH_PATH_VARIABLE})",
            path,
        )
        return None
    on_stack = [p for p, _ in scope.stack]
    if resolved in on_stack:
        files = [s for _, s in scope.stack[on_stack.index(resolved) :]] + [shown]
        problems.add(
            f"subsystem {name!r}: include cycle: {' includes '.join(files)}", path, block=name
        )
        return None
    return resolved, shown


_FILES: OrderedDict[tuple, tuple[Source | None, list[DiagramError], list[DiagramError]]]
_FILES = OrderedDict()
_FILES_LOCK = threading.Lock()


def _read_file(name: str, found: tuple[Path, str], scope: Scope, context: str) -> Source | None:
    """The checked text of the subsystem file of block ``name`` (read once per version of
    the file, whatever the number of its instances); None when it has mistakes (reported
    once per load, followed by ``context``, the chain of including blocks)."""
    path, shown = found
    try:
        stat = path.stat()
        key = (path, shown, stat.st_mtime_ns, stat.st_size)
        with _FILES_LOCK:  # loads may run in threads (a sweep's workers)
            cached = _FILES.get(key)
        if cached is None:
            cached = _parse_file(path.read_text(encoding="utf-8"), shown)
            with _FILES_LOCK:
                _FILES[key] = cached
                while len(_FILES) > _CACHED_FILES:
                    _FILES.popitem(last=False)
        source, errors, notes = cached
    except (OSError, UnicodeDecodeError) as exc:
        reason = "not UTF-8 text" if isinstance(exc, UnicodeDecodeError) else exc.strerror
        scope.problems.add(
            f"subsystem {name!r}: cannot read {shown}: {reason}", ("blocks", name, "file")
        )
        return None
    if path not in scope.loading.reported and (errors or notes):
        scope.loading.reported.add(path)
        scope.problems.errors.extend(
            type(e)(e.message + context, block=e.block, port=e.port, location=e.location)
            for e in errors + notes
        )
    return None if errors else source


def _parse_file(
    text: str, shown: str
) -> tuple[Source | None, list[DiagramError], list[DiagramError]]:
    """A subsystem file's values, the mistakes that keep it from being read (YAML, the
    schema), and those that do not: keys that only a diagram that runs has, no interface."""
    from blocks.diagram_file.schema import schema_errors

    try:
        source, errors = read_source(text, shown, caps={"blocks": MAX_BLOCKS})
    except DiagramError as exc:
        return None, [exc], []
    errors = errors + schema_errors(source)
    if errors or not isinstance(source.data, dict):
        return source, errors, []
    notes = [
        DiagramError(
            f"a subsystem file says nothing of running: {key!r} belongs in the diagram that "
            "includes it",
            location=str(source.key_at((key,))),
        )
        for key in RUN_KEYS
        if key in source.data
    ]
    if not source.data.get("inputs") and not source.data.get("outputs"):
        notes.append(
            DiagramError(
                "a subsystem file declares its interface: inputs: and outputs:, each wired "
                "to inner ports (this file has neither)",
                location=str(source.at(())),
            )
        )
    return source, errors, notes


def is_subsystem_file(path: str | os.PathLike[str]) -> bool:
    """Whether the YAML file at ``path`` declares an interface (``inputs:`` or ``outputs:``):
    a subsystem file, included by diagrams, not run on its own. False for what cannot be read
    (the loader says why)."""
    try:
        source, _ = read_source(Path(path).read_text(encoding="utf-8"), str(path))
    except (OSError, UnicodeDecodeError, DiagramError):
        return False
    return isinstance(source.data, dict) and ("inputs" in source.data or "outputs" in source.data)


def load_subsystem(
    path: str | os.PathLike[str],
    *,
    parameters: Mapping[str, Any] | None = None,
    resolve_code: bool = True,
    search_path: Sequence[str | os.PathLike[str]] | None = None,
) -> Subsystem:
    """The subsystem file at ``path`` as a :class:`~blocks.engine.subsystem.Subsystem`, for a
    diagram built in Python: ``diagram.add("controller", load_subsystem(path, ...))``.

    ``parameters`` are the values passed to the file's parameters, as an including block
    passes them: numbers, lists of them, numpy arrays, ``Members``, or text read as
    ``--set`` reads it (an expression of no names: there is no including scope). The
    subsystem's ``diagram`` is its inner diagram. DiagramFileError lists every mistake.
    """
    from blocks.diagram_file.locate import Mark
    from blocks.diagram_file.parameters import override_data, override_value

    file = Path(path)
    label = f"load_subsystem({file.name})"
    problems = Problems(Source(label, None))
    passed: dict[str, Any] = {}
    for key, value in (parameters or {}).items():
        try:
            passed[str(key)] = (
                override_value(value) if isinstance(value, str) else override_data(value)
            )
        except DiagramError as exc:
            problems.add(f"parameter {key!r}: {exc.message}", Mark(label, 0, 0))
    problems.raise_if_any()
    name = file.stem if file.stem.isidentifier() else "subsystem"
    spec = {"type": "subsystem", "file": file.name, "parameters": passed}
    source = Source(label, {"blocks": {name: spec}}, values={(): Mark(label, 0, 0)})
    problems = Problems(source)
    folder = file.parent.resolve()
    reader = Reader(env={}, folder=folder, resolve_code=resolve_code, hints=problems.hints)
    loading = Loading((folder,), search_folders(search_path), reader.files, reader.imported)
    built = build_subsystem(name, spec, Scope("", problems, reader, loading))
    problems.raise_if_any()
    if built is None:  # pragma: no cover - a subsystem that is not built says why
        raise DiagramError(f"{file}: the subsystem could not be built")
    return built
