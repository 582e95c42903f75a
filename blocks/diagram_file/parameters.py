"""The ``parameters`` section, and ``--set`` overrides of parameters and block parameters."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from blocks.diagram_file.hints import similar
from blocks.diagram_file.locate import Mark, Source, TooLarge, read_source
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


def apply_overrides(source: Source, overrides: Mapping[str, Any], problems: Problems) -> None:
    """Put ``NAME=VALUE`` and ``block.param=VALUE`` overrides into the file's values.

    A value is text (read as ``--set`` reads it) or the data of :func:`override_data`.
    """
    data = source.data
    parameters = data.get("parameters") or {}
    blocks = data.get("blocks") or {}
    for name, given in overrides.items():
        shown = given if isinstance(given, str) else _text(given)
        mark = Mark(f"--set {name}={_short(shown)}", 0, 0)
        try:
            value = override_value(given) if isinstance(given, str) else override_data(given)
        except DiagramError as exc:
            problems.add(exc.message, mark)
            continue
        if "." in name:
            block, _, param = name.partition(".")
            if block not in blocks:
                problems.add(f"no block called {block!r}{_close(block, blocks)}", mark)
                continue
            if param == "type" or not param.isidentifier():
                problems.add(f"{param!r} cannot be set; give a parameter of block {block!r}", mark)
                continue
            path = ("blocks", block, param)
            blocks[block][param] = value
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
        _relocate(source, path, value, mark)


def _relocate(source: Source, path: tuple, value: Any, mark: Mark) -> None:
    """Errors in an overridden value point at the command line option."""
    for positions in (source.values, source.text_starts):
        for p in [p for p in positions if p[: len(path)] == path]:
            del positions[p]
    stack = [(path, value)]
    while stack:
        p, v = stack.pop()
        source.values[p] = mark
        if isinstance(v, list):
            stack.extend(((*p, i), x) for i, x in enumerate(v))
        elif isinstance(v, dict):
            stack.extend(((*p, k), x) for k, x in v.items())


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


def evaluate_parameters(source: Source, reader: Reader, problems: Problems) -> dict[str, Any]:
    """The parameters in file order, each read with the earlier ones in scope."""
    raw = source.data.get("parameters") or {}
    values: dict[str, Any] = {}
    for name, value in raw.items():
        try:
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
