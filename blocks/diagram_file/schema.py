"""Checking a diagram file's structure against the published JSON Schema.

The schema (``blocks/schema/diagram.schema.json``) is the format's one
definition for the loader and for editors; this module turns each schema
violation into a :class:`DiagramError` at the offending key or value, with the
closest known key for a misspelt one, and reports them all at once.
"""

from __future__ import annotations

import difflib
import json
from functools import cache
from importlib import resources
from typing import Any

import jsonschema

from blocks.diagram_file.locate import Source
from blocks.errors import DiagramError

_KIND = {
    "object": "a mapping",
    "array": "a list",
    "string": "a string",
    "number": "a number",
    "integer": "an integer",
    "boolean": "true or false",
    "null": "empty",
}


@cache
def diagram_schema() -> dict[str, Any]:
    """The JSON Schema of diagram files, as shipped in the package."""
    text = resources.files("blocks.schema").joinpath("diagram.schema.json").read_text()
    return json.loads(text)


@cache
def _validator() -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(diagram_schema())


def schema_errors(source: Source) -> list[DiagramError]:
    """Every violation of the schema in ``source``, in file order."""
    if not isinstance(source.data, dict):
        got = _kind_of(source.data)
        return [
            DiagramError(
                f"a diagram file is a mapping with blocks, connections, ...; this one is {got}",
                location=str(source.at(())),
            )
        ]
    errors = []
    for error in _validator().iter_errors(source.data):
        errors.extend(_translate(error, source))
    unique = {(str(e.location), e.message): e for e in errors}
    return sorted(unique.values(), key=lambda e: _sort_key(str(e.location)))


def _sort_key(location: str) -> tuple[int, int]:
    parts = location.rsplit(":", 2)
    try:
        return int(parts[1]), int(parts[2])
    except (IndexError, ValueError):
        return 0, 0


_SINGULAR = {
    "plots": "plot",
    "axes": "axes",
    "connections": "connection",
    "record": "record entry",
    "signals": "signal",
    "hlines": "reference line",
    "markers": "marker",
    "labels": "label",
}


def _where(path: tuple) -> str:
    """A path said the way a reader of the file would: "block 'arm' key 'q0'", "plot 2"."""
    if not path:
        return "the file"
    if path[0] == "blocks" and len(path) >= 2:
        rest = ".".join(str(p) for p in path[2:])
        return f"block {path[1]!r}" + (f" key {rest!r}" if rest else "")
    words: list[str] = []
    for k, part in enumerate(path):
        if isinstance(part, int):
            continue
        if k + 1 < len(path) and isinstance(path[k + 1], int):
            words.append(f"{_SINGULAR.get(part, part)} {path[k + 1] + 1}")
        else:
            words.append(repr(part) if not words else f"key {part!r}")
    return ", ".join(words)


def _translate(error: jsonschema.ValidationError, source: Source) -> list[DiagramError]:
    path = tuple(error.absolute_path)
    location = str(source.at(path))
    validator = error.validator
    if validator == "additionalProperties" and isinstance(error.instance, dict):
        allowed = sorted(error.schema.get("properties", {}))
        out = []
        for key in error.instance:
            if key in allowed:
                continue
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            out.append(
                DiagramError(
                    f"unknown key {key!r} in {_where(path)}{hint} "
                    f"(known keys: {', '.join(allowed)})",
                    location=str(source.key_at((*path, key))),
                )
            )
        return out
    if validator == "required":
        return [
            DiagramError(
                f"{_where(path)}: {error.message.replace(' property', ' key')}", location=location
            )
        ]
    if validator in ("oneOf", "anyOf") and isinstance(error.instance, dict):
        inner = _matching_branch(error)
        if inner:
            return [e for sub in inner for e in _translate(sub, source)]
    if validator in ("oneOf", "anyOf", "pattern", "propertyNames") or "x-error" in error.schema:
        hint = error.schema.get("x-error") or _best_hint(error)
        key = error.instance
        if isinstance(key, str) and _is_key_of(path, key, source):  # a bad name (propertyNames)
            return [
                DiagramError(
                    f"{_show(key)} in {_where(path)}: {hint}",
                    location=str(source.key_at((*path, key))),
                )
            ]
        got = "" if isinstance(error.instance, (dict, list)) else f", got {_show(error.instance)}"
        return [DiagramError(f"{_where(path)}: {hint}{got}", location=location)]
    if validator == "type":
        wanted = error.validator_value
        wanted = [wanted] if isinstance(wanted, str) else wanted
        kinds = " or ".join(_KIND.get(w, w) for w in wanted)
        return [
            DiagramError(
                f"{_where(path)} must be {kinds}, got {_kind_of(error.instance)}",
                location=location,
            )
        ]
    if validator == "minProperties":
        return [DiagramError(f"{_where(path)} is empty", location=location)]
    return [DiagramError(f"{_where(path)}: {error.message}", location=location)]


def _matching_branch(error: jsonschema.ValidationError) -> list[jsonschema.ValidationError]:
    """The errors of the one alternative whose type fits the value (a mapping), if just one."""
    branches: dict[int, list[jsonschema.ValidationError]] = {}
    for sub in error.context or ():
        branches.setdefault(sub.relative_schema_path[0], []).append(sub)
    fitting = [
        errs
        for errs in branches.values()
        if not any(e.validator == "type" and not e.relative_path for e in errs)
    ]
    return fitting[0] if len(fitting) == 1 else []


def _is_key_of(path: tuple, key: str, source: Source) -> bool:
    """Whether ``key`` is a key of the mapping at ``path`` (not a value there)."""
    return (*path, key) in source.keys and not isinstance(_value_at(source.data, path), str)


def _value_at(data: Any, path: tuple) -> Any:
    for p in path:
        data = data[p]
    return data


def _best_hint(error: jsonschema.ValidationError) -> str:
    for sub in error.context or ():
        hint = sub.schema.get("x-error") if isinstance(sub.schema, dict) else None
        if hint:
            return hint
    best = jsonschema.exceptions.best_match(error.context or [error])
    return best.message if best is not None else error.message


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _kind_of(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    if isinstance(value, str):
        return f"the string {_show(value)}"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__
