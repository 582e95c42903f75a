"""The ``sweep`` section: what ``blocks sweep`` varies, measures and keeps (docs/yaml-reference.md).

The schema has checked the section's shape; here each swept parameter is
checked to be a parameter of the file or a ``block.param`` of one of its
blocks, each dimension's numbers are read (expressions of the parameters, as
everywhere in the file), each metric is parsed and its signals and names
checked against the diagram, and each kept signal is checked to be an output
port. Every mistake is reported at its line, as the loader's other sections
are; the result is a :class:`~blocks.sweep.spec.SweepSpec`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection, Mapping
from typing import Any

from blocks.diagram_file.hints import similar
from blocks.diagram_file.problems import Problems
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.members import Members
from blocks.engine.scoped_names import owner_and_member
from blocks.engine.subsystem import Subsystem, find_block
from blocks.errors import DiagramError
from blocks.expressions import ExpressionError
from blocks.sweep.metrics import TIME, parameter_names, parse_metric, signal_references
from blocks.sweep.spec import (
    DEFAULT_CHUNK,
    DEFAULT_SEED,
    DISTRIBUTION_KEYS,
    RESERVED,
    Distribution,
    Grid,
    Samples,
    SpecProblem,
    SweepSpec,
    read_dimension,
)

SECTION = "sweep"
#: A metric's name (as the schema's ``identifier``): it names a Zarr array and a variable.
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def read_sweep(
    section: Mapping[str, Any] | None,
    reader: Reader,
    problems: Problems,
    diagram: Diagram,
) -> SweepSpec | None:
    """The ``sweep`` section as a SweepSpec (None when absent); its mistakes into ``problems``."""
    if section is None:
        return None
    data = problems.source.data
    dimensions: list[Grid | Distribution] = []
    for name, raw in (section.get("parameters") or {}).items():
        path = (SECTION, "parameters", name)
        message = swept_name_problem(name, data, diagram)
        if message:
            problems.add(message, path, key=True)
            continue
        dimension = read_located(name, raw, reader, problems, path)
        if dimension is not None:
            dimensions.append(dimension)
    samples = None
    if "samples" in section:
        given = section["samples"]
        samples = Samples(
            n=given.get("n", 1),
            method=given.get("method", "random"),
            seed=given.get("seed", DEFAULT_SEED),
        )
    metrics = _metrics(section.get("metrics") or {}, reader, problems, diagram)
    keep = _keep(section.get("keep") or [], problems, diagram)
    spec = SweepSpec(
        grids=tuple(d for d in dimensions if isinstance(d, Grid)),
        distributions=tuple(d for d in dimensions if isinstance(d, Distribution)),
        samples=samples,
        metrics=tuple(metrics.items()),
        keep=tuple(keep),
        decimate=section.get("decimate", 1),
        chunk=section.get("chunk", DEFAULT_CHUNK),
    )
    drawn = [
        raw
        for raw in (section.get("parameters") or {}).values()
        if isinstance(raw, Mapping) and set(raw) & set(DISTRIBUTION_KEYS)
    ]
    if samples is not None and not drawn:  # --set may draw one: a warning
        reader.notes.append(
            (
                "samples: no parameter is drawn here ({uniform: [lo, hi]} or "
                "{normal: [mean, sd]}): the samples are unused unless --set draws one",
                (SECTION, "samples"),
            )
        )
    for name in sorted(set(metrics) & set(spec.names)):
        problems.add(metric_name_problem(name, spec.names), (SECTION, "metrics", name), key=True)
    for message, dimension in spec.problems():
        path = (SECTION, "parameters", dimension.name) if dimension else (SECTION,)
        problems.add(message, path, key=True)
    return spec


def read_located(
    name: str, raw: Any, reader: Reader, problems: Problems, path: tuple
) -> Grid | Distribution | None:
    """The dimension ``raw`` of parameter ``name`` written at ``path`` (None: reported)."""
    where = str(problems.source.key_at(path))

    def number(value: Any, sub: tuple) -> float:
        return read_number(reader, value, (*path, *sub))

    try:
        return read_dimension(name, raw, number, where)
    except SpecProblem as exc:
        problems.add(f"sweep {name}: {exc.message}", (*path, *exc.path))
    except ValueProblem as exc:
        problems.add(exc.message and f"sweep {name}: {exc.message}", exc.path)
    return None


def read_number(reader: Reader, raw: Any, path: tuple) -> float:
    """One finite number (or an expression of the parameters giving one) at ``path``."""
    value = reader.read(raw, path=path)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueProblem(f"give a finite number, got {value!r}", path)
    return float(value)


def swept_name_problem(
    name: str, data: Mapping[str, Any], diagram: Diagram, section: str = SECTION
) -> str | None:
    """Why ``name`` cannot be swept (None: it can): a file parameter or ``block.param``.

    ``section`` begins the message (``tune`` and ``fit`` vary parameters the same way).
    """
    parameters = data.get("parameters") or {}
    if "." not in name:
        if name in parameters:
            return None
        close = similar(name, [str(p) for p in parameters], n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        return f"{section}: no parameter called {name!r}{hint}; a block's parameter is block.param"
    owner, param = owner_and_member(name)
    head = owner.partition(".")[0]
    blocks = data.get("blocks") or {}
    if head not in blocks:
        close = similar(head, [str(b) for b in blocks], n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        return f"{section} {name}: no block called {head!r}{hint}"
    if param == "type" or not param.isidentifier():
        return f"{section} {name}: {param!r} is not a parameter of block {owner!r}"
    spec = blocks[head] if isinstance(blocks[head], Mapping) else {}
    block = find_block(diagram, owner)
    known: list[str] | None
    if owner == head and spec.get("type") != "subsystem":
        type_name = spec.get("type")  # the block may have failed to build: its type still says
        known = _parameters_of(type_name)
    elif block is None:
        built = find_block(diagram, head) is not None  # else its mistake is reported already
        return f"{section} {name}: no block called {owner!r}" if built else None
    elif isinstance(block, Subsystem):
        type_name, known = f"subsystem {owner!r}", list(block.parameters_given)
    else:
        type_name = block.type_name
        known = _parameters_of(type_name)
    if known is not None and param not in known:
        close = similar(param, known, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        return (
            f"{section} {name}: {type_name} has no parameter {param!r}{hint} "
            f"(its parameters: {', '.join(known) or '(none)'})"
        )
    return None


def _parameters_of(type_name: Any) -> list[str] | None:
    """The constructor parameters of a block type (None: unknown type, reported elsewhere)."""
    from blocks.library.registry import block_types, describe

    if not isinstance(type_name, str) or type_name not in block_types():
        return None
    return [p.name for p in describe(type_name).parameters]


def _metrics(
    metrics: Mapping[str, Any], reader: Reader, problems: Problems, diagram: Diagram
) -> dict[str, str]:
    """The metrics that parse and name what the diagram has (the others are reported)."""
    declared = set(problems.source.data.get("blocks") or {})
    good: dict[str, str] = {}
    for name, text in metrics.items():
        path = (SECTION, "metrics", name)
        message = metric_name_problem(name)
        if message:
            problems.add(message, path, key=True)
            continue
        expression = located_metric(name, text, path, reader, problems, diagram, declared)
        if expression is not None:
            good[name] = expression
    return good


def located_metric(
    name: str,
    text: Any,
    path: tuple,
    reader: Reader,
    problems: Problems,
    diagram: Diagram,
    declared: Collection[str] = frozenset(),
) -> str | None:
    """The metric written ``text`` at ``path`` if it is one (:func:`check_metric`), else None
    with each of its mistakes in ``problems`` at its place in the text."""
    expression, found = check_metric(name, text, reader, diagram, declared)
    for message, part in found:
        if not message:
            continue  # reported where the block or parameter is
        if isinstance(part, int):
            where = problems.source.within(path, part)
        elif isinstance(part, str):
            where = within_metric(problems, path, text, part)
        else:
            where = problems.source.at(path)
        problems.add(message, where)
    return expression if expression is not None and not found else None


def metric_name_problem(name: str, swept: Collection[str] = ()) -> str | None:
    """Why ``name`` cannot name a metric (None: it can): not an identifier, a name the
    results give their own variables (:data:`~blocks.sweep.spec.RESERVED`), or a swept
    parameter's."""
    if not IDENTIFIER.fullmatch(name):
        return (
            f"metric {name!r}: a metric's name starts with a letter and contains letters, "
            "digits and underscores"
        )
    if name in RESERVED:
        return (
            f"metric {name!r}: the results name their own {RESERVED[name]} {name!r}: give "
            "the metric another name"
        )
    if name in swept:
        return f"metric {name!r} has the name of a swept parameter: give it another"
    return None


def check_metric(
    name: str,
    text: Any,
    reader: Reader,
    diagram: Diagram,
    declared: Collection[str] = frozenset(),
) -> tuple[str | None, list[tuple[str, int | str | None]]]:
    """Metric ``name`` written ``text`` checked against the diagram and the parameters.

    Returns the expression's text (None when it does not parse) and its
    mistakes, each ``(message, where in the text)``: a 0-based column, the name
    concerned, or None (the whole text). A message "" is a mistake reported
    elsewhere (a block or parameter that failed). The parameters a metric uses
    are marked used in ``reader``.
    """
    try:
        expression = parse_metric(text)
    except ExpressionError as exc:
        return None, [(f"metric {name!r}: {exc.message}", (exc.column or 1) - 1)]
    reader.used |= parameter_names(expression)
    found: list[tuple[str, int | str | None]] = []
    for ref, (signal, component) in signal_references(expression).items():
        message = signal_problem(signal, component, diagram, set(declared))
        if message is not None:
            found.append((message and f"metric {name!r}: {message}", ref))
    for parameter in sorted(parameter_names(expression)):
        message = _parameter_problem(parameter, reader)
        if message is not None:
            found.append((message and f"metric {name!r}: {message}", parameter))
    return expression.text, found


def _parameter_problem(name: str, reader: Reader) -> str | None:
    if name in reader.failed:
        return ""  # reported where the parameter is defined
    if name not in reader.env:
        close = similar(name, [*reader.env, TIME], n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        return (
            f"undefined name {name!r}{hint} (a metric uses signals block.port[i], the time t "
            "and the diagram's parameters)"
        )
    value = reader.env[name]
    values = value.values if isinstance(value, Members) else [value]
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return f"parameter {name!r} is not a number: a metric uses numbers"
    return None


def signal_problem(
    signal: str,
    component: int | None,
    diagram: Diagram,
    declared: set[str] | frozenset = frozenset(),
) -> str | None:
    """Why ``signal`` (``block.port``, component or None) cannot be read (None: it can).

    A block in ``declared`` that the diagram lacks failed to build: "" (reported there).
    """
    block, port = owner_and_member(signal)
    if find_block(diagram, block) is None:
        head = block.partition(".")[0]
        return "" if head in declared else f"no block called {block!r} (in {signal})"
    try:
        width = diagram.port_of(Endpoint(block, port), output=True, inside=True).width
    except DiagramError as exc:
        return exc.message
    if component is None and width != 1:
        return f"{signal} has width {width}: a metric reads one component, {signal}[i]"
    if component is not None and component >= width:
        return (
            f"{signal} has width {width}: component [{component}] does not exist "
            f"(components are 0 to {width - 1})"
        )
    return None


def within_metric(problems: Problems, path: tuple, text: str, part: str) -> Any:
    """The position of ``part`` (a name) in the metric's text, else of the text."""
    found = re.search(rf"(?<![\w.]){re.escape(part)}(?![\w\[])", text)
    if found is None and part in text:
        return problems.source.within(path, text.index(part))
    return problems.source.within(path, found.start()) if found else problems.source.at(path)


def _keep(keep: list[str], problems: Problems, diagram: Diagram) -> list[str]:
    """The kept signals that are output ports (the others are reported)."""
    declared = set(problems.source.data.get("blocks") or {})
    good: list[str] = []
    for i, text in enumerate(keep):
        signal = text.strip()
        block, port = owner_and_member(signal)
        message = None
        if find_block(diagram, block) is None:
            head = block.partition(".")[0]
            message = "" if head in declared else f"keep: no block called {block!r}"
        else:
            try:
                diagram.port_of(Endpoint(block, port), output=True, inside=True)
            except DiagramError as exc:
                message = f"keep: {exc.message}"
        if message is not None:
            problems.add(message, (SECTION, "keep", i))
        elif signal not in good:
            good.append(signal)
    return good
