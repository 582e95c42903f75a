"""An SSP package as a diagram of ``fmu`` blocks: what ``blocks run figure1.ssp`` runs.

Each component becomes an ``fmu`` block of its name; each connection a
diagram connection; each parameter binding a start value; the default
experiment gives the duration, and each FMU's default step size its
communication step. Ports are made from connectors as the fmu block makes
them: ``x[1]``, ``x[2]`` are one port ``x`` (``pid.u[1]`` is ``pid_u``), so a
package written from a diagram, one block a component, records the same
signal names as the diagram. An input connector no connection drives is not a
port: it keeps its start value (SSP 1.0, 5.2.1). Where the connections do
not follow whole arrays in order, the connectors involved become ports of
their own (``F[2]`` -> ``F_2``).

The package is unpacked into a temporary folder that lives as long as the
diagram (removed when the diagram is collected, or at exit). This module's
:func:`load_diagram` is the loader of the diagram file format ``.ssp``
(entry-point group ``blocks.diagram_formats``).
"""

from __future__ import annotations

import math
import os
import re
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import unquote

from fmpy.model_description import ModelDescription

from blocks.diagram_file.loader import DiagramFile
from blocks.engine.diagram import Diagram
from blocks.errors import DiagramError
from fmu.block import FMUBlock
from fmu.description import load_description
from fmu.ports import port_name
from fmu.ssp.archive import remove_folder, unpack
from fmu.ssp.errors import SSPFileError, fail, problem
from fmu.ssp.model import Component, SystemStructure
from fmu.ssp.namespaces import DEFAULT_SSD
from fmu.ssp.reader import ReadPackage, read_package
from fmu.ssp.references import resolve

_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")
_CONNECTORS = "5.2.1 Connectors"

Key = tuple[str, str]  # (component, connector)


def load_diagram(
    path: str | os.PathLike[str],
    *,
    overrides: Mapping[str, Any] | None = None,
    duration: float | None = None,
    resolve_code: bool = True,
) -> DiagramFile:
    """The SSP package at ``path`` as a :class:`~blocks.diagram_file.DiagramFile`.

    ``overrides`` maps ``component.variable`` to a value (text as ``--set``
    gives it, or a number) applied over the package's parameter bindings;
    ``duration`` (s) replaces the default experiment's. ``resolve_code`` has
    nothing to resolve here (an SSP holds no Python): the FMUs' archives and
    descriptions are read, no binary is loaded.
    """
    read = read_package(str(path))
    run_for = duration if duration is not None else _duration(read.structure, read)
    if run_for is not None and not (run_for > 0 and math.isfinite(run_for)):
        raise DiagramError(f"the duration must be positive, got {run_for!r}", location=str(path))
    folder = unpack(read.package)
    try:
        built = build_diagram(read, folder, overrides or {})
    except BaseException:
        remove_folder(folder)
        raise
    weakref.finalize(built.diagram, remove_folder, folder)
    return DiagramFile(
        diagram=built.diagram,
        path=str(path),
        base_step=None,
        duration=run_for,
        parameters={},
        plots=[],
        recorded=built.recorded,
        locations=built.locations,
        overrides={k: str(v) for k, v in (overrides or {}).items()},
        warnings=built.warnings,
    )


@dataclass
class BuiltDiagram:
    """The imported diagram, what it records, where each block was declared, what was odd."""

    diagram: Diagram
    recorded: list[str] = field(default_factory=list)
    locations: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def build_diagram(read: ReadPackage, folder: Path, overrides: Mapping[str, Any]) -> BuiltDiagram:
    """The diagram of ``read``'s system, its FMUs in the unpacked ``folder``."""
    structure, package = read.structure, read.package
    where = package.where(DEFAULT_SSD)
    descriptions = {}
    found: list[DiagramError] = []
    for component in structure.components:
        member = resolve(unquote(component.source.split("#")[0]))
        try:
            md = load_description(str(folder / member), member)
        except DiagramError as exc:
            raise fail(f"{where}:{component.line}", f"component {component.name!r}: {exc}") from exc
        descriptions[component.name] = (folder / member, md)
        found += _connector_problems(component, md, member, where)
    if found:
        raise SSPFileError(found)
    ports = Ports(structure)
    built = BuiltDiagram(Diagram(structure.name or structure.system, structure.description))
    steps = {
        name: md.defaultExperiment.stepSize
        for name, (_, md) in descriptions.items()
        if md.defaultExperiment is not None and md.defaultExperiment.stepSize
    }
    for component in structure.components:
        file, md = descriptions[component.name]
        step = steps.get(component.name) or (min(map(float, steps.values())) if steps else None)
        if step is None:
            raise fail(
                f"{where}:{component.line}",
                f"component {component.name!r}: no FMU of the package gives a "
                "DefaultExperiment stepSize, so blocks has no communication step to use",
            )
        start_values, notes = _start_values(component, md, overrides)
        built.warnings += [f"{where}:{line}: warning: {text}" for line, text in notes]
        implementation = {"any": "auto"}.get(component.implementation, component.implementation)
        at = f"{where}:{component.line}"
        try:
            block = FMUBlock(
                str(file),
                dt=float(step),
                inputs=ports.inputs(component.name),
                outputs=ports.outputs(component.name),
                start_values=start_values,
                interface=implementation,
            )
        except DiagramError as exc:
            raise fail(at, f"component {component.name!r}: {exc}") from exc
        built.diagram.add(component.name, block)
        built.locations[component.name] = at
    for source, target in ports.wires():
        built.diagram.connect(source, target)
    unknown = [k for k in overrides if k.split(".")[0] not in built.diagram.blocks]
    if unknown:
        raise DiagramError(
            f"--set {unknown[0]}: no component {unknown[0].split('.')[0]!r}; the components "
            f"are {', '.join(built.diagram.blocks)}"
        )
    built.recorded = _record(structure, ports, built.diagram, where)
    return built


def _connector_problems(
    component: Component, md: ModelDescription, member: str, where: str
) -> list[DiagramError]:
    """Connectors that are not variables of the FMU, or whose kind is not its causality."""
    variables = {v.name: v for v in md.modelVariables}
    found = []
    for connector in component.connectors:
        variable = variables.get(connector.name)
        at = f"{where}:{connector.line}"
        if variable is None:
            found.append(
                problem(
                    at,
                    f"ssd:Connector {connector.name!r} of component {component.name!r} is not a "
                    f"variable of {member}",
                    _CONNECTORS,
                )
            )
        elif connector.kind not in _kinds(variable.causality):
            found.append(
                problem(
                    at,
                    f"ssd:Connector {connector.name!r} of component {component.name!r} has kind "
                    f"{connector.kind!r}, but the FMU's variable has causality "
                    f"{variable.causality!r}",
                    _CONNECTORS,
                )
            )
    return found


def _kinds(causality: str) -> tuple[str, ...]:
    """The connector kinds a variable of ``causality`` may have: the causality itself (5.2.1)."""
    return ("parameter", causality) if causality == "structuralParameter" else (causality,)


class Ports:
    """The fmu blocks' ports over the connectors, and the wires between them.

    A port is a list of connectors. Connectors ``b[1]``..``b[n]`` of a component
    start as one port ``b``; an input port is wired when its connectors are
    driven, in order, by all the connectors of one output port. Where that
    fails, the input's connectors and the outputs driving them are split into
    one port each, until every input port is driven by one output port.
    """

    def __init__(self, structure: SystemStructure) -> None:
        self.driver: dict[Key, Key] = {
            (c.target_element, c.target_connector): (c.source_element, c.source_connector)
            for c in structure.connections
        }
        self.groups: dict[Key, tuple[Key, ...]] = {}  # each connector -> its port's connectors
        self.names: dict[tuple[Key, ...], str] = {}
        for component in structure.components:
            for kind in ("input", "output"):
                connectors = [
                    c.name
                    for c in component.connectors
                    if c.kind == kind
                    and (kind == "output" or (component.name, c.name) in self.driver)
                ]
                for base, names in _by_base(connectors).items():
                    self._group(component.name, base, names)
        self._split_until_wired()

    def _group(self, element: str, base: str, names: list[str]) -> None:
        keys = tuple((element, n) for n in names)
        for key in keys:
            self.groups[key] = keys
        self.names[keys] = port_name(base)

    def _split(self, keys: tuple[Key, ...]) -> bool:
        if len(keys) == 1:
            return False
        del self.names[keys]
        for key in keys:
            self._group(key[0], key[1], [key[1]])
        return True

    def _split_until_wired(self) -> None:
        changed = True
        while changed:
            changed = False
            for keys in list(self.names):
                if keys not in self.names or keys[0] not in self.driver:
                    continue
                drivers = tuple(self.driver.get(k) for k in keys)
                if drivers[0] is not None and self.groups.get(drivers[0]) == drivers:
                    continue
                changed |= self._split(keys)
                for driver in {self.groups[d] for d in drivers if d is not None}:
                    changed |= self._split(driver)

    def _ports(self, element: str, inputs: bool) -> dict[str, list[str]]:
        ports: dict[str, list[str]] = {}
        for keys, name in self.names.items():
            if keys[0][0] == element and (keys[0] in self.driver) == inputs:
                if name in ports:
                    raise DiagramError(
                        f"component {element!r}: connectors {', '.join(k[1] for k in keys)} and "
                        f"{', '.join(ports[name])} would both be port {name!r}"
                    )
                ports[name] = [k[1] for k in keys]
        return ports

    def inputs(self, element: str) -> dict[str, list[str]]:
        """The input ports of component ``element``: port name -> connectors."""
        return self._ports(element, inputs=True)

    def outputs(self, element: str) -> dict[str, list[str]]:
        """The output ports of component ``element``: port name -> connectors."""
        return self._ports(element, inputs=False)

    def port_of(self, key: Key) -> str | None:
        """``component.port`` holding connector ``key``, or None if it is no port."""
        keys = self.groups.get(key)
        return f"{key[0]}.{self.names[keys]}" if keys else None

    def wires(self) -> list[tuple[str, str]]:
        """``(source, target)`` endpoints, one per input port."""
        return [
            (self.port_of(self.driver[keys[0]]), f"{keys[0][0]}.{name}")
            for keys, name in self.names.items()
            if keys[0] in self.driver
        ]


def _by_base(names: list[str]) -> dict[str, list[str]]:
    """Connector names by array base, elements in index order (``x[2]``, ``x[1]`` -> ``x``)."""
    present = set(names)
    grouped: dict[str, list[tuple[int, str]]] = {}
    for name in names:
        m = _ELEMENT.match(name)
        if m and m.group("base") not in present:
            grouped.setdefault(m.group("base"), []).append((int(m.group("index")), name))
        else:
            grouped.setdefault(name, []).append((0, name))
    return {base: [n for _, n in sorted(items)] for base, items in grouped.items()}


def _start_values(
    component: Component, md: ModelDescription, overrides: Mapping[str, Any]
) -> tuple[dict[str, Any], list[tuple[int, str]]]:
    """The component's bound values that the FMU can take, and notes on those it cannot.

    A value for a name the FMU does not have is ignored (SSP 1.0, 5.2.3); so is
    one for a variable that is not a parameter or input (calculated, constant),
    with a note.
    """
    variables = {v.name: v for v in md.modelVariables}
    values: dict[str, Any] = {}
    notes = []
    for parameter in component.parameters:
        variable = variables.get(parameter.name)
        if variable is None:
            continue
        settable = variable.causality in ("parameter", "input") and variable.variability != (
            "constant"
        )
        if not settable:
            notes.append(
                (
                    parameter.line,
                    f"component {component.name!r}: {parameter.name!r} (causality "
                    f"{variable.causality}) cannot take a start value; its binding is ignored",
                )
            )
            continue
        values[parameter.name] = parameter.value
    prefix = component.name + "."
    for key, value in overrides.items():
        if key.startswith(prefix):
            values[key[len(prefix) :]] = _override_value(value)
    return values, notes


def _override_value(value: Any) -> Any:
    """``--set`` text as a number or a boolean (``2``, ``0.5``, ``true``); others as given."""
    if not isinstance(value, str):
        return value
    text = value.strip()
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    return text


def _record(structure: SystemStructure, ports: Ports, diagram: Diagram, where: str) -> list[str]:
    """Record the package's signals (:func:`recorded_signals`) in ``diagram``; returns them."""
    signals = recorded_signals(structure, ports, where)
    if signals:
        name, n = "recorder", 0
        while name in diagram.blocks:
            n += 1
            name = f"recorder_{n}"
        diagram.record(*signals, recorder=name)
    return signals


def recorded_signals(structure: SystemStructure, ports: Ports, where: str) -> list[str]:
    """The signals a run records, ``component.port`` as its results name them.

    Those of the package's record annotation, else every output port. The one
    naming of both ``blocks run`` and ``blocks ssp inspect``.
    """
    recorded: dict[str, None] = {}
    if structure.recorded is None:
        for component in structure.components:
            recorded.update(
                dict.fromkeys(f"{component.name}.{p}" for p in ports.outputs(component.name))
            )
    for signal in structure.recorded or ():
        component = structure.component(signal.element)
        names = [c.name for c in component.connectors if c.kind == "output"] if component else []
        members = _by_base(names).get(signal.connector) or (
            [signal.connector] if signal.connector in names else []
        )
        if not members:
            raise fail(
                f"{where}:{signal.line}",
                f"the recorded signal {signal.element}.{signal.connector} is not an output "
                "connector of a component",
            )
        recorded.update(dict.fromkeys(ports.port_of((signal.element, m)) for m in members))
    return list(recorded)


def _duration(structure: SystemStructure, read: ReadPackage) -> float | None:
    """The default experiment's stop time; blocks runs from t = 0."""
    start = structure.start_time or 0.0
    if start != 0.0:
        raise fail(
            read.package.where(DEFAULT_SSD),
            f"ssd:DefaultExperiment startTime is {start:g}; blocks runs from t = 0",
        )
    return structure.stop_time
