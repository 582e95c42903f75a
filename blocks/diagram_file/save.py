"""Writing a diagram built in Python as a diagram file, so that loading it gives it back.

Each block is written as its registered type and the constructor arguments it
keeps (:meth:`Block.parameters`); arguments equal to their defaults are left
out. Numbers are written exactly (PyYAML writes a float's ``repr``); numpy
arrays become lists; python-control systems become ``tf``/``ss`` literals;
``Members`` become ``{members: [...]}``; a function is written as
``module:function`` when that name imports the very same object (a lambda
cannot be saved). The recorder called ``recorder`` becomes the ``record``
section; every other connection one line ``a.y -> b.u``. A subsystem (one of a flattened
diagram's ``hierarchy``, or a ``Subsystem`` block) is written inline, its values as its
blocks took them.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from typing import Any

import control
import numpy as np
import yaml

from blocks.engine.diagram import Diagram
from blocks.engine.members import Members
from blocks.engine.recorder import Recorder
from blocks.engine.results import write_atomic
from blocks.engine.scoped_names import join
from blocks.engine.subsystem import Subsystem
from blocks.errors import DiagramError
from blocks.library.registry import block_types, describe

RECORD_BLOCK = "recorder"


def diagram_to_yaml(
    diagram: Diagram, *, base_step: float | None = None, duration: float | None = None
) -> str:
    """The text of a diagram file that loads back to ``diagram``."""
    data: dict[str, Any] = {"name": diagram.name}
    if diagram.description:
        data["description"] = diagram.description
    if base_step is not None:
        data["base_step"] = float(base_step)
    if duration is not None:
        data["duration"] = float(duration)
    level = diagram.hierarchy.diagram if diagram.hierarchy is not None else diagram
    record = level.blocks.get(RECORD_BLOCK)
    record = record if isinstance(record, Recorder) else None
    data |= _body(level, record)
    if record is not None:
        data["record"] = (
            {"signals": list(record.signals), "dt": record.dt}
            if record.dt is not None
            else list(record.signals)
        )
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100)


def _body(level: Diagram, record: Recorder | None = None, scope: str = "") -> dict[str, Any]:
    """The ``blocks`` and ``connections`` of one level; a subsystem is written inline."""
    registered = block_types()
    blocks: dict[str, Any] = {}
    for name, block in level.blocks.items():
        if record is not None and block is record:
            continue
        if isinstance(block, Subsystem):
            blocks[name] = _subsystem(block, join(scope, name))
            continue
        type_name = block.type_name
        if registered.get(type_name) is not type(block):
            raise DiagramError(
                f"block {join(scope, name)!r} is a {type(block).__name__}, which is not a "
                "registered block type; register it to save the diagram",
                block=join(scope, name),
            )
        blocks[name] = {"type": type_name} | _parameters(join(scope, name), block)
    connections = [
        str(c)
        for c in level.connections
        if not (record is not None and c.target.block == RECORD_BLOCK)
    ]
    return {"blocks": blocks, "connections": connections}


def _subsystem(sub: Subsystem, scope: str) -> dict[str, Any]:
    """An inline subsystem: its interface (with the units it declares) and its body."""
    inputs: dict[str, Any] = {}
    for name, ends in sub.inputs.items():
        to = [str(e) for e in ends]
        written = to[0] if len(to) == 1 else to
        inputs[name] = {"to": written, "unit": sub.units[name]} if name in sub.units else written
    outputs = {
        name: {"from": end, "unit": sub.units[name]} if name in sub.units else end
        for name, end in sub.outputs.items()
    }
    return {"type": "subsystem", "inputs": inputs, "outputs": outputs} | _body(
        sub.diagram, scope=scope
    )


def save_diagram(
    diagram: Diagram,
    path: str | os.PathLike[str],
    *,
    base_step: float | None = None,
    duration: float | None = None,
) -> Path:
    """Write ``diagram`` to ``path`` as a diagram file (atomically)."""
    text = diagram_to_yaml(diagram, base_step=base_step, duration=duration)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(target, text.encode("utf-8"))


def _parameters(name: str, block: Any) -> dict[str, Any]:
    defaults = {p.name: p for p in describe(block.type_name).parameters}
    out = {}
    for key, value in block.parameters().items():
        info = defaults.get(key)
        if info is not None and not info.required and _same_default(value, info.default):
            continue
        try:
            out[key] = to_yaml_value(value)
        except DiagramError as exc:
            raise DiagramError(
                f"block {name!r} parameter {key!r}: {exc.message}", block=name
            ) from exc
    return out


def _same_default(value: Any, default: Any) -> bool:
    simple = (type(None), bool, int, float, str)
    if isinstance(value, simple) and isinstance(default, simple):
        return value == default and isinstance(value, bool) == isinstance(default, bool)
    if isinstance(default, tuple) and isinstance(value, (list, tuple)):
        return list(value) == list(default)
    return False


def to_yaml_value(value: Any) -> Any:
    """``value`` as plain YAML data that the loader reads back to an equal value."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        return value
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [to_yaml_value(v) for v in value]
    if isinstance(value, dict):
        return {str(k): to_yaml_value(v) for k, v in value.items()}
    if isinstance(value, Members):
        return {"members": [to_yaml_value(v) for v in value.values]}
    if isinstance(value, control.TransferFunction):
        return _tf_literal(value)
    if isinstance(value, control.StateSpace):
        body = {k: np.asarray(getattr(value, k), dtype=float).tolist() for k in "ABCD"}
        return _with_dt({"ss": body}, value.dt)
    if callable(value):
        return _code_reference(value)
    raise DiagramError(f"a {type(value).__name__} cannot be written in a diagram file")


def _tf_literal(system: Any) -> dict[str, Any]:
    num, den = system.num, system.den
    if system.ninputs == 1 and system.noutputs == 1:
        body = {
            "num": np.asarray(num[0][0], float).tolist(),
            "den": np.asarray(den[0][0], float).tolist(),
        }
    else:
        body = {
            "num": [[np.asarray(c, float).tolist() for c in row] for row in num],
            "den": [[np.asarray(c, float).tolist() for c in row] for row in den],
        }
    return _with_dt({"tf": body}, system.dt)


def _with_dt(literal: dict[str, Any], dt: Any) -> dict[str, Any]:
    if dt is True:
        raise DiagramError("a discrete system with dt=True cannot be saved; give its period")
    if dt not in (None, 0) and float(dt) != 0.0:
        literal["dt"] = float(dt)
    return literal


def _code_reference(fn: Any) -> str:
    from blocks.diagram_file.code_reference import UnresolvedCode

    if isinstance(fn, UnresolvedCode):  # loaded without its code: written back as it was
        return str(fn.reference)
    module, qualname = getattr(fn, "__module__", None), getattr(fn, "__qualname__", "")
    if not module or "<" in qualname:
        raise DiagramError(
            f"{fn!r} has no importable name (a lambda or a local function cannot be saved)"
        )
    if "." in qualname or qualname.startswith("_"):
        raise DiagramError(
            f"{module}:{qualname} is not a public module-level function; a diagram file "
            "refers only to those"
        )
    try:
        obj: Any = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise DiagramError(f"{module}:{qualname} does not import: {exc}") from exc
    if obj is not fn:
        raise DiagramError(f"{module}:{qualname} imports another object than {fn!r}")
    return f"{module}:{qualname}"


class _Dumper(yaml.SafeDumper):
    """Vectors and matrices of numbers inline (``[1.0, 2.0]``), everything else in blocks."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flat = all(
        not isinstance(v, (list, dict))
        or (isinstance(v, list) and all(not isinstance(x, (list, dict)) for x in v))
        for v in data
    )
    numeric = all(not isinstance(v, dict) for v in data)
    return dumper.represent_sequence(
        "tag:yaml.org,2002:seq",
        data,
        flow_style=bool(data)
        and flat
        and numeric
        and not all(isinstance(v, str) and "->" in v for v in data),
    )


def _represent_str(dumper: yaml.SafeDumper, data: str) -> yaml.Node:
    if "\n" in data.rstrip("\n"):
        style = "|"
    elif len(data) > 80:
        style = ">"
    else:
        style = None
    return dumper.represent_scalar("tag:yaml.org,2002:str", data, style=style)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(str, _represent_str)
