"""The ``tune`` and ``fit`` sections: what ``blocks tune`` and ``blocks fit`` vary and measure.

The schema has checked the sections' shapes; here each varied parameter is
checked to be a parameter of the file or a ``block.param`` of one of its blocks
(as a sweep's), its bounds and start read (numbers, or expressions of the
parameters), the cost and every constraint parsed as metrics and checked against
the diagram, each fitted signal checked to be a component of an output port, and
the data file checked to lie inside the file's folder. Every mistake is reported
at its line (docs/yaml-reference.md#tune, #fit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from blocks.design.spec import (
    LEVEL,
    MAX_ITERATIONS,
    MAX_RUNS,
    TIME,
    TOLERANCE,
    FitSpec,
    TuneSpec,
    Varied,
)
from blocks.diagram_file.problems import Problems
from blocks.diagram_file.sweep_section import (
    located_metric,
    read_number,
    signal_problem,
    swept_name_problem,
)
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.engine.diagram import Diagram
from blocks.expressions import ExpressionError


def read_tune(
    section: Mapping[str, Any] | None, reader: Reader, problems: Problems, diagram: Diagram
) -> TuneSpec | None:
    """The ``tune`` section as a TuneSpec (None when absent); its mistakes into ``problems``."""
    if section is None:
        return None
    parameters = _varied("tune", section.get("parameters") or {}, reader, problems, diagram)
    declared = set(problems.source.data.get("blocks") or {})
    path = ("tune", "minimize")
    cost = located_metric(
        "minimize", section.get("minimize"), path, reader, problems, diagram, declared
    )
    constraints = []
    for i, text in enumerate(section.get("subject_to") or []):
        where = ("tune", "subject_to", i)
        checked = located_metric(
            f"subject_to[{i}]", text, where, reader, problems, diagram, declared
        )
        if checked is None:
            continue
        from blocks.design.tune import parse_constraint

        try:
            parse_constraint(text)
        except ExpressionError as exc:
            problems.add(f"subject_to[{i}]: {exc.message}", where)
            continue
        constraints.append(text.strip())
    duration = _seconds(section, "tune", reader, problems)
    return TuneSpec(
        parameters=tuple(parameters),
        minimize=cost or "",
        subject_to=tuple(constraints),
        method=section.get("method", "SLSQP"),
        max_iterations=section.get("max_iterations", MAX_ITERATIONS),
        tolerance=float(section.get("tolerance", TOLERANCE)),
        duration=duration,
    )


def read_fit(
    section: Mapping[str, Any] | None, reader: Reader, problems: Problems, diagram: Diagram
) -> FitSpec | None:
    """The ``fit`` section as a FitSpec (None when absent); its mistakes into ``problems``."""
    if section is None:
        return None
    parameters = _varied("fit", section.get("parameters") or {}, reader, problems, diagram)
    declared = set(problems.source.data.get("blocks") or {})
    signals = []
    for ref, column in (section.get("signals") or {}).items():
        signal, _, rest = ref.strip().partition("[")
        component = int(rest.rstrip("]")) if rest else None
        message = signal_problem(signal, component, diagram, declared)
        if message:
            problems.add(f"fit: {message}", ("fit", "signals", ref), key=True)
        elif message is None:
            signals.append((f"{signal}[{component or 0}]", str(column)))
    data = section.get("data")
    if data is not None:
        try:
            reader.check_in_folder(data, ("fit", "data"))
            data = reader.file_path(data)
        except ValueProblem as exc:
            problems.add(f"fit: data: {exc.message}", exc.path)
            data = None
    return FitSpec(
        parameters=tuple(parameters),
        signals=tuple(signals),
        data=data,
        time=section.get("time", TIME),
        level=float(section.get("level", LEVEL)),
        max_runs=section.get("max_runs", MAX_RUNS),
        duration=_seconds(section, "fit", reader, problems),
    )


def _varied(
    section: str, entries: Mapping[str, Any], reader: Reader, problems: Problems, diagram: Diagram
) -> list[Varied]:
    """Each varied parameter with its bounds and start (the others reported)."""
    data = problems.source.data
    out = []
    for name, raw in entries.items():
        path = (section, "parameters", name)
        message = swept_name_problem(name, data, diagram, section)
        if message:
            problems.add(message, path, key=True)
            continue
        bounds, start = (raw, None) if isinstance(raw, list) else _entry(raw)
        lower, upper = -math.inf, math.inf
        try:
            if bounds is not None:
                sub = (*path, "bounds") if isinstance(raw, Mapping) else path
                lower, upper = (read_number(reader, b, (*sub, i)) for i, b in enumerate(bounds))
                if not lower < upper:
                    raise ValueProblem(
                        f"{section} {name}: the lower bound {lower:g} is not below the upper "
                        f"{upper:g}",
                        sub,
                    )
            if start is not None:
                start = read_number(reader, start, (*path, "start"))
                if not lower <= start <= upper:
                    raise ValueProblem(
                        f"{section} {name}: the start {start:g} is outside its bounds "
                        f"[{lower:g}, {upper:g}]",
                        (*path, "start"),
                    )
        except ValueProblem as exc:
            if exc.message:
                message = exc.message
                if not message.startswith(f"{section} "):
                    message = f"{section} {name}: {message}"
                problems.add(message, exc.path)
            continue
        if section == "tune" and bounds is None:
            problems.add(f"tune {name}: give its bounds, [lower, upper]", path)
            continue
        out.append(Varied(name, lower, upper, start, str(problems.source.key_at(path))))
    return out


def _entry(raw: Any) -> tuple[Any, Any]:
    if raw is None:
        return None, None
    return raw.get("bounds"), raw.get("start")


def _seconds(section: Mapping[str, Any], name: str, reader: Reader, problems: Problems) -> Any:
    if "duration" not in section:
        return None
    try:
        value = read_number(reader, section["duration"], (name, "duration"))
    except ValueProblem as exc:
        problems.add(f"{name}: duration: {exc.message}", exc.path)
        return None
    if value <= 0:
        problems.add(f"{name}: the duration must be positive, got {value:g}", (name, "duration"))
        return None
    return value
