"""The ``parameters`` section, and ``--set`` overrides of parameters and block parameters."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.diagram_file.hints import similar
from blocks.diagram_file.locate import Mark, Region, Source, TooLarge, read_source
from blocks.diagram_file.problems import Problems
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.engine.members import Members
from blocks.errors import DiagramError
from blocks.expressions import CONSTANTS, ExpressionError, parse_expression


def override_value(text: str, where: str = "--set") -> Any:
    """A ``--set`` value: read as YAML (``5``, ``[1, 2]``, ``k * 2``), text if it is not.

    It is read as a diagram file is, with the same caps (nodes, nesting):
    TooLarge past them.
    """
    try:
        source, errors = read_source(text, where)
    except TooLarge:
        raise
    except DiagramError:
        return text
    if errors:  # a duplicate key
        raise errors[0]
    return source.data


def override_data(value: Any) -> Any:
    """A Python value given as an override, as the data a diagram file would hold.

    Text is read as ``--set`` reads it (:func:`override_value`); numbers, lists and
    tuples of them, numpy arrays and ``Members`` become what the file would say
    (``Members([1, 2])`` is ``{members: [1, 2]}``). Anything else is refused with
    its type.
    """
    if isinstance(value, str):
        return value
    if isinstance(value, bool | int | float):
        return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Members):
        return {"members": [override_data(v) for v in value.values]}
    if isinstance(value, list | tuple):
        return [override_data(v) for v in value]
    raise DiagramError(
        f"an override is text, a number, a list of them or Members, not "
        f"{type(value).__name__} {_short(repr(value))}"
    )


@dataclass(frozen=True)
class Override:
    """A ``--set`` value as file data, for the name it has in the part of the diagram it
    is applied to (``impedance.M`` inside subsystem ``controller`` for
    ``--set controller.impedance.M=2``), and the option's mark for messages."""

    name: str
    value: Any
    mark: Mark


def read_overrides(overrides: Mapping[str, Any], problems: Problems) -> list[Override]:
    """``NAME=VALUE`` overrides as data; a value is text (read as ``--set`` reads it) or
    the data of :func:`override_data`. A value that cannot be read is reported."""
    items = []
    for name, given in overrides.items():
        shown = given if isinstance(given, str) else _text(given)
        mark = Mark(f"--set {name}={_short(shown)}", 0, 0)
        try:
            value = override_value(given) if isinstance(given, str) else override_data(given)
        except DiagramError as exc:
            problems.add(exc.message, mark)
            continue
        items.append(Override(name, value, mark))
    return items


def apply_overrides(
    source: Source | Region, overrides: list[Override], problems: Problems
) -> dict[str, list[Override]]:
    """Put ``NAME=VALUE`` and ``block.param=VALUE`` overrides into the values of a diagram
    (or of a subsystem's body).

    ``subsystem.param`` sets a parameter that a subsystem block passes; a longer name
    (``subsystem.block.param``, ``subsystem.inner.param``) is for the body of that
    subsystem: those are returned, by subsystem block, with the subsystem's name taken off.
    """
    data = source.data
    parameters = data.get("parameters") or {}
    blocks = data.get("blocks") or {}
    inner: dict[str, list[Override]] = {}
    for item in overrides:
        name, value, mark = item.name, item.value, item.mark
        block, dot, param = name.partition(".")
        if dot:
            if block not in blocks:
                problems.add(f"no block called {block!r}{_close(block, blocks)}", mark)
                continue
            spec = blocks[block]
            if spec.get("type") == "subsystem" and "." in param:
                inner.setdefault(block, []).append(Override(param, value, mark))
                continue
            if "." in param:
                problems.add(
                    f"block {block!r} is a {spec.get('type')}, not a subsystem: "
                    f"{param!r} is not one of its parameters",
                    mark,
                )
                continue
            if param == "type" or not param.isidentifier():
                problems.add(f"{param!r} cannot be set; give a parameter of block {block!r}", mark)
                continue
            if spec.get("type") == "subsystem":
                message = _subsystem_parameter_problem(block, spec, param)
                if message:
                    problems.add(message, mark)
                    continue
                if not isinstance(spec.get("parameters"), dict):
                    spec["parameters"] = {}
                path = ("blocks", block, "parameters", param)
                spec["parameters"][param] = value
            else:
                path = ("blocks", block, param)
                spec[param] = value
        else:
            if name not in parameters:
                problems.add(
                    f"no parameter called {name!r}{_close(name, parameters)}; "
                    "use block.param=VALUE for a block's parameter",
                    mark,
                )
                continue
            path = ("parameters", name)
            parameters[name] = value
        source.relocate(path, value, mark)
    return inner


def _subsystem_parameter_problem(block: str, spec: Mapping[str, Any], param: str) -> str | None:
    """Why ``--set block.param`` cannot set a parameter of the subsystem block (None: it can).

    An inline subsystem's parameters are the ones it declares; a file's are checked
    against the file when it is read."""
    if param == "file":
        return f"'file' cannot be set; give a parameter of subsystem {block!r}"
    declared = spec.get("parameters") or {}
    if "file" not in spec and param not in declared:
        return (
            f"subsystem {block!r} has no parameter {param!r}{_close(param, declared)} "
            f"(its parameters: {', '.join(declared) or '(none)'})"
        )
    return None


def _text(data: Any) -> str:
    """Override data as the file's text would write it (``[1.0, 2.0]``, ``{members: [...]}``)."""
    if isinstance(data, dict):
        return "{" + ", ".join(f"{k}: {_text(v)}" for k, v in data.items()) + "}"
    if isinstance(data, list):
        return "[" + ", ".join(_text(v) for v in data) + "]"
    return repr(data)


def _short(text: str) -> str:
    """An option's value as shown in a message: at most 60 characters."""
    return text if len(text) <= 60 else text[:57] + "..."


def _close(name: str, known: Mapping[str, Any]) -> str:
    close = similar(name, [str(k) for k in known], n=3)
    return f"; did you mean {', '.join(close)}?" if close else ""


#: A value passed to a subsystem that failed to evaluate (reported where it is written).
FAILED = object()


def evaluate_parameters(
    source: Source | Region,
    reader: Reader,
    problems: Problems,
    given: Mapping[str, Any] | None = None,
    missing: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The parameters in file order, each read with the earlier ones in scope.

    For a subsystem file, ``given`` holds the values that the including block passes
    (evaluated already, in its own scope; :data:`FAILED` for one that did not evaluate):
    each replaces the default written here. A parameter written without a default
    (``Kp: ~``) and not given is reported by ``missing(name)``.
    """
    raw = source.data.get("parameters") or {}
    values: dict[str, Any] = {}
    for name, value in raw.items():
        try:
            if given is not None and name in given:
                if given[name] is FAILED:
                    reader.failed.add(name)
                    continue
                values[name] = given[name]
            elif given is not None and value is None:
                if missing is not None:
                    missing(name)
                reader.failed.add(name)
                continue
            else:
                values[name] = reader.read(value, path=("parameters", name))
        except ValueProblem as exc:
            message = exc.message
            later = _later_names(value, name, raw) if message else []
            if later:
                below = ", ".join(repr(n) for n in later)
                message += (
                    f" ({below} {'is' if len(later) == 1 else 'are'} defined below {name!r}: "
                    "a parameter sees only the parameters above it)"
                )
            problems.add(
                message and f"parameter {name!r}: {message}",
                exc.path or ("parameters", name),
            )
            reader.failed.add(name)
            continue
        reader.env[name] = values[name]
        if name in CONSTANTS:  # below here the name means the parameter
            reader.shadowed.add(name)
            reader.notes.append(
                (
                    f"parameter {name!r} hides the constant {name} (= {CONSTANTS[name]:.6g}) "
                    "in the expressions below it",
                    ("parameters", name),
                )
            )
    _check_member_counts(values, problems)
    return values


def _check_member_counts(values: Mapping[str, Any], problems: Problems) -> None:
    """Every ``{members: [...]}`` parameter has the same count (one run per member)."""
    counts = {name: len(v) for name, v in values.items() if isinstance(v, Members)}
    if len(set(counts.values())) < 2:
        return
    first, n = next(iter(counts.items()))
    for name, count in counts.items():
        if count != n:
            problems.add(
                f"parameter {name!r} has {count} members, but {first!r} has {n}: every "
                "members value of a diagram has the same count",
                ("parameters", name),
            )


def _later_names(value: Any, name: str, raw: Mapping[str, Any]) -> list[str]:
    """The parameters defined after ``name`` that its expression ``value`` uses."""
    if not isinstance(value, str):
        return []
    try:
        used = parse_expression(value).names
    except ExpressionError:
        return []
    order = list(raw)
    return [n for n in order[order.index(name) + 1 :] if n in used]
