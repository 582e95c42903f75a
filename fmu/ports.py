"""The fmu block's ports mapped onto FMU variables (see ``docs/fmu.md``, *Variable mapping*).

The block's ports are lists of FMU variables:

* a variable name (``"u"``) gives a port named after the variable, its name
  made an identifier (``"body.v"`` -> ``body_v``); an FMI 3.0 array variable
  (with ``<Dimension>``) gives a port of its number of elements;
* an array base name (``"x"`` where the FMU has ``x[1]``, ``x[2]``, ...) gives
  one vector port ``x`` of the array's width, in index order;
* a mapping ``{port: [var, var, ...]}`` names the port and groups any variables.

Without a list, the inputs are every variable of causality ``input`` and the
outputs every variable of causality ``output``, arrays grouped as above.
Everything here is linear in the number of variables.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from fmpy.model_description import ModelDescription, ModelVariable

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
    """A block port and the FMU variables behind its components, in order.

    ``sizes[i]`` is the number of components variable ``i`` carries (1 for a
    scalar, its element count for an FMI 3.0 array).
    """

    port: Port
    variables: tuple[ModelVariable, ...]
    sizes: tuple[int, ...]


class VariableIndex:
    """The variables of a model description by name, and the elements ``x[i]`` by base name."""

    def __init__(self, md: ModelDescription, label: str) -> None:
        self.md = md
        self.label = label
        self.by_name: dict[str, ModelVariable] = {v.name: v for v in md.modelVariables}
        elements: dict[str, list[tuple[int, str]]] = {}
        for name in self.by_name:
            m = _ELEMENT.match(name)
            if m:
                elements.setdefault(m.group("base"), []).append((int(m.group("index")), name))
        self.elements = {base: [n for _, n in sorted(items)] for base, items in elements.items()}

    def variable(self, name: str, what: str) -> ModelVariable:
        """The variable ``name``; FMUFileError with the closest names otherwise."""
        var = self.by_name.get(name)
        if var is None:
            raise FMUFileError(self.label, self.unknown(name, what))
        return var

    def element_names(self, base: str, what: str) -> list[str]:
        """The names ``base[1]``, ``base[2]``, ... in index order; FMUFileError if none."""
        names = self.elements.get(base)
        if not names:
            raise FMUFileError(self.label, self.unknown(base, what))
        return names

    def unknown(self, name: str, what: str) -> str:
        """The message for a name the FMU does not have, with the closest ones."""
        close = difflib.get_close_matches(name, list(self.by_name), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        return f"has no variable {name!r} (asked for as a block {what}){hint}"

    def size(self, var: ModelVariable) -> int:
        """Components of ``var``: 1, or an FMI 3.0 array's element count (start dimensions)."""
        shape = getattr(var, "shape", None) or ()
        size = math.prod(shape)
        if size < 1:
            raise FMUFileError(
                self.label, f"array variable {var.name!r} has shape {shape}: no element to map"
            )
        return size


def port_name(variable_name: str) -> str:
    """An identifier for a port carrying variable ``variable_name`` (``a.b[2]`` -> ``a_b_2``)."""
    name = re.sub(r"\W+", "_", variable_name).strip("_")
    if not name or name[0].isdigit():
        name = "v_" + name
    return name


def map_ports(
    index: VariableIndex, spec: PortSpec, causalities: tuple[str, ...], what: str
) -> tuple[MappedPort, ...]:
    """The ports of ``spec`` (see the module docstring) over the variables of ``index``.

    ``causalities`` are those a variable of this side may have; ``what`` is
    ``"input"`` or ``"output"`` for the messages.
    """
    label = index.label
    if spec is None:
        names = [v.name for v in index.md.modelVariables if v.causality == causalities[0]]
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
            if name in index.by_name:
                items.append((port_name(name), [name]))
            else:
                items.append((port_name(name), index.element_names(name, what)))
    ports = []
    seen: set[str] = set()
    for port, names in items:
        if not names:
            raise FMUFileError(label, f"{what} port {port!r} lists no variable")
        variables = [_port_variable(index, name, causalities, what, seen) for name in names]
        sizes = tuple(index.size(v) for v in variables)
        first = variables[0]
        unit = first.unit or (first.declaredType and first.declaredType.unit) or ""
        description = first.description or ""
        if len(variables) > 1:
            description = description or ", ".join(names)
        ports.append(
            MappedPort(Port(port, sum(sizes), unit or "", description), tuple(variables), sizes)
        )
    return tuple(ports)


def _port_variable(
    index: VariableIndex, name: str, causalities: tuple[str, ...], what: str, seen: set[str]
) -> ModelVariable:
    label = index.label
    var = index.variable(name, what)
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
    return var


def _group_defaults(names: list[str]) -> list[str]:
    """Variable names with array elements ``x[i]`` folded into their base name, in order."""
    present = set(names)
    grouped: dict[str, None] = {}
    for name in names:
        m = _ELEMENT.match(name)
        key = m.group("base") if m and m.group("base") not in present else name
        grouped.setdefault(key, None)
    return list(grouped)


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
        deps: dict[str, None] = {}
        for var in mp.variables:
            listed = declared.get(id(var))
            names = (
                all_inputs
                if listed is None
                else [port_of[id(d)] for d in listed if id(d) in port_of]
            )
            deps.update(dict.fromkeys(names))
        result[mp.port.name] = list(deps)
    return result
