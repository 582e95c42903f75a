"""What an FMU declares: its validated model description, and the block's ports mapped onto it.

Variable mapping (see ``docs/fmu.md``). The block's ports are lists of FMU
variables:

* a variable name (``"u"``) gives a scalar port named after the variable, its
  name made an identifier (``"body.v"`` -> ``body_v``);
* an array base name (``"x"`` where the FMU has ``x[1]``, ``x[2]``, ...) gives
  one vector port ``x`` of the array's width, in index order;
* a mapping ``{port: [var, var, ...]}`` names the port and groups any variables.

Without a list, the inputs are every variable of causality ``input`` and the
outputs every variable of causality ``output``, arrays grouped as above.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ModelVariable, ValidationError
from fmpy.validation import validate_fmu

from blocks.engine.block import Port
from fmu.errors import FMUFileError

REAL_TYPES = ("Real", "Float64", "Float32")
INTEGER_TYPES = (
    "Integer",
    "Int32",
    "Int64",
    "Int16",
    "Int8",
    "UInt32",
    "UInt16",
    "UInt8",
    "UInt64",
)
PORT_TYPES = REAL_TYPES + INTEGER_TYPES + ("Boolean", "Enumeration")
_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")

PortSpec = Sequence[str] | Mapping[str, str | Sequence[str]] | None


@dataclass(frozen=True)
class MappedPort:
    """A block port and the FMU variables behind its components, in order."""

    port: Port
    variables: tuple[ModelVariable, ...]


def load_description(path: str, label: str) -> ModelDescription:
    """The model description of the FMU at ``path``, validated with :mod:`fmpy.validation`."""
    problems = validate_fmu(str(path))
    if problems:
        listed = "; ".join(problems[:5]) + (" ..." if len(problems) > 5 else "")
        raise FMUFileError(label, f"invalid model description: {listed}")
    try:
        return read_model_description(str(path), validate=True)
    except ValidationError as exc:
        raise FMUFileError(label, f"invalid model description: {exc}") from exc
    except Exception as exc:  # lxml, zip or attribute errors of a malformed FMU
        raise FMUFileError(label, f"cannot read modelDescription.xml: {exc}") from exc


def port_name(variable_name: str) -> str:
    """An identifier for a port carrying variable ``variable_name`` (``a.b[2]`` -> ``a_b_2``)."""
    name = re.sub(r"\W+", "_", variable_name).strip("_")
    if not name or name[0].isdigit():
        name = "v_" + name
    return name


def map_ports(
    md: ModelDescription, spec: PortSpec, causalities: tuple[str, ...], label: str, what: str
) -> tuple[MappedPort, ...]:
    """The ports of ``spec`` (see the module docstring) over the variables of ``md``.

    ``causalities`` are those a variable of this side may have; ``what`` is
    ``"input"`` or ``"output"`` for the messages.
    """
    by_name = {v.name: v for v in md.modelVariables}
    if spec is None:
        names = [v.name for v in md.modelVariables if v.causality == causalities[0]]
        spec = _group_defaults(names)
    if isinstance(spec, str):
        spec = [spec]
    if isinstance(spec, Mapping):
        items = [
            (port, [vars_] if isinstance(vars_, str) else list(vars_))
            for port, vars_ in spec.items()
        ]
    else:
        items = []
        for name in spec:
            if name in by_name:
                items.append((port_name(name), [name]))
            else:
                items.append((port_name(name), _array_elements(name, by_name, label, what)))
    ports = []
    seen: set[str] = set()
    for port, names in items:
        if not names:
            raise FMUFileError(label, f"{what} port {port!r} lists no variable")
        variables = []
        for name in names:
            var = by_name.get(name)
            if var is None:
                raise FMUFileError(label, _unknown(name, by_name, what))
            if var.causality not in causalities:
                raise FMUFileError(
                    label,
                    f"variable {name!r} has causality {var.causality!r}; a block {what} must be "
                    f"one of {', '.join(causalities)}",
                )
            if var.type not in PORT_TYPES:
                raise FMUFileError(label, f"variable {name!r} of type {var.type} cannot be a port")
            if name in seen:
                raise FMUFileError(label, f"variable {name!r} is mapped to two {what} ports")
            seen.add(name)
            variables.append(var)
        unit = (
            variables[0].unit
            or (variables[0].declaredType and variables[0].declaredType.unit)
            or ""
        )
        description = variables[0].description or ""
        if len(variables) > 1:
            description = description or ", ".join(names)
        ports.append(
            MappedPort(Port(port, len(variables), unit or "", description), tuple(variables))
        )
    return tuple(ports)


def _group_defaults(names: list[str]) -> list[str]:
    """Variable names with array elements ``x[i]`` folded into their base name, in order."""
    grouped: list[str] = []
    for name in names:
        m = _ELEMENT.match(name)
        key = m.group("base") if m and m.group("base") not in names else name
        if key not in grouped:
            grouped.append(key)
    return grouped


def _array_elements(base: str, by_name: Mapping[str, ModelVariable], label: str, what: str):
    indexed = []
    for name in by_name:
        m = _ELEMENT.match(name)
        if m and m.group("base") == base:
            indexed.append((int(m.group("index")), name))
    if not indexed:
        raise FMUFileError(label, _unknown(base, by_name, what))
    indexed.sort()
    return [name for _, name in indexed]


def _unknown(name: str, by_name: Mapping[str, Any], what: str) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(by_name), n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return f"has no variable {name!r} (asked for as a block {what}){hint}"


def feedthrough(
    md: ModelDescription, inputs: Sequence[MappedPort], outputs: Sequence[MappedPort]
) -> dict[str, list[str]]:
    """Which input ports each output port depends on directly, from the ModelStructure.

    An output without declared dependencies (or a variable the ModelStructure
    does not list) depends on every input: the FMI default, conservative.
    """
    declared = {id(u.variable): u.dependencies for u in md.outputs}
    port_of = {id(v): mp.port.name for mp in inputs for v in mp.variables}
    all_inputs = [mp.port.name for mp in inputs]
    result: dict[str, list[str]] = {}
    for mp in outputs:
        deps: list[str] = []
        for var in mp.variables:
            listed = declared.get(id(var))
            names = (
                all_inputs
                if listed is None
                else [port_of[id(d)] for d in listed if id(d) in port_of]
            )
            deps.extend(n for n in names if n not in deps)
        result[mp.port.name] = deps
    return result


def resolve_start_values(
    md: ModelDescription, values: Mapping[str, Any], label: str
) -> list[tuple[ModelVariable, Any]]:
    """``(variable, value)`` pairs for the parameter start values the user gave.

    A name may be an array base (``q0`` for ``q0[1]``, ``q0[2]``) given a list.
    Values are converted to the variable's type; a wrong name or type is an error.
    """
    by_name = {v.name: v for v in md.modelVariables}
    pairs = []
    for name, value in values.items():
        if name in by_name:
            targets, vals = [by_name[name]], [value]
        else:
            elements = _array_elements(name, by_name, label, "parameter")
            vals = list(value) if isinstance(value, (list, tuple)) else None
            if vals is None or len(vals) != len(elements):
                raise FMUFileError(
                    label,
                    f"parameter {name!r} has {len(elements)} elements; give a list of as many",
                )
            targets = [by_name[n] for n in elements]
        for var, val in zip(targets, vals, strict=True):
            if var.causality not in ("parameter", "structuralParameter", "input") or (
                var.variability == "constant"
            ):
                raise FMUFileError(
                    label,
                    f"variable {var.name!r} (causality {var.causality}, variability "
                    f"{var.variability}) cannot be given a start value",
                )
            pairs.append((var, _convert(var, val, label)))
    return pairs


def _convert(var: ModelVariable, value: Any, label: str) -> Any:
    """``value`` as the Python type of ``var``'s FMI type; FMUFileError if it does not fit."""
    kind = var.type
    ok = True
    if kind in REAL_TYPES:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        converted = float(value) if ok else None
    elif kind in INTEGER_TYPES or kind == "Enumeration":
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value == int(value)
        converted = int(value) if ok else None
    elif kind == "Boolean":
        ok = isinstance(value, (bool, int)) and value in (0, 1)
        converted = bool(value) if ok else None
    elif kind == "String":
        ok = isinstance(value, str)
        converted = value
    else:
        raise FMUFileError(label, f"parameter {var.name!r} has type {kind}, which cannot be set")
    if not ok:
        raise FMUFileError(label, f"parameter {var.name!r} is of type {kind}; {value!r} is not")
    return converted
