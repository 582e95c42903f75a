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
from blocks.engine.subsystem import Subsystem, flatten
from blocks.errors import DiagramError
from fmu.block import FMUBlock
from fmu.description import load_description
from fmu.ports import port_name
from fmu.ssp.archive import remove_folder, unpack
from fmu.ssp.errors import SSPFileError, fail, problem
from fmu.ssp.model import Component, Connector, System, SystemStructure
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
    """The diagram of ``read``'s system, its FMUs in the unpacked ``folder``; each nested
    system a subsystem (flattened: its fmu blocks named by their path)."""
    structure, package = read.structure, read.package
    where = package.where(DEFAULT_SSD)
    descriptions = {}
    found: list[DiagramError] = []
    components = structure.all_components()
    for path, component in components:
        member = resolve(unquote(component.source.split("#")[0]))
        try:
            md = load_description(str(folder / member), member)
        except DiagramError as exc:
            raise fail(f"{where}:{component.line}", f"component {path!r}: {exc}") from exc
        descriptions[path] = (folder / member, md)
        found += _connector_problems(component, md, member, where, path)
    if found:
        raise SSPFileError(found)
    unknown = [k for k in overrides if _owner(k, descriptions) is None]
    if unknown:
        raise DiagramError(
            f"--set {unknown[0]}: no component {unknown[0].rpartition('.')[0]!r}; the "
            f"components are {', '.join(descriptions)}"
        )
    steps = {
        name: md.defaultExperiment.stepSize
        for name, (_, md) in descriptions.items()
        if md.defaultExperiment is not None and md.defaultExperiment.stepSize
    }
    level = _Level(structure, Ports(structure), descriptions, steps, overrides, where)
    built = BuiltDiagram(level.diagram("", structure))
    built.locations, built.warnings = level.locations, level.warnings
    if structure.systems:
        built.diagram = flatten(built.diagram)
    built.recorded = _record(structure, level.ports, built.diagram, where)
    return built


class _Level:
    """Builds the diagram of each level of a package: fmu blocks, and a subsystem per
    nested system."""

    def __init__(
        self,
        structure: SystemStructure,
        ports: Ports,
        descriptions: dict[str, tuple[Path, ModelDescription]],
        steps: dict[str, Any],
        overrides: Mapping[str, Any],
        where: str,
    ) -> None:
        self.structure, self.ports, self.descriptions = structure, ports, descriptions
        self.steps, self.overrides, self.where = steps, overrides, where
        self.locations: dict[str, str] = {}
        self.warnings: list[str] = []
        self.wires = ports.written_wires()

    def diagram(self, path: str, level: System | SystemStructure) -> Diagram:
        """The diagram of the level ``path``: its components and its nested systems, named
        as in it, and the connections written in it."""
        name = (level.name or level.system) if isinstance(level, SystemStructure) else level.name
        diagram = Diagram(name, level.description)
        for component in level.components:
            diagram.add(component.name, self.block(_join(path, component.name), component))
        for system in level.systems:
            full = _join(path, system.name)
            inner = self.diagram(full, system)
            inputs: dict[str, list[str]] = {n: [] for n in self.ports.inputs(full)}
            outputs: dict[str, str] = {}
            for source, target, (at, from_own, into_own) in self.wires:
                if at == full and from_own:
                    inputs[_port(source)].append(_local(full, target))
                elif at == full and into_own:
                    outputs[_port(target)] = _local(full, source)
            at = f"{self.where}:{system.line}"
            try:
                block = Subsystem(inner, inputs=inputs, outputs=outputs, label=system.name)
            except DiagramError as exc:
                raise fail(at, f"nested system {full!r}: {exc}") from exc
            diagram.add(system.name, block)
            self.locations[full] = at
        for source, target, (at, from_own, into_own) in self.wires:
            if at == path and not (from_own or into_own):
                diagram.connect(_local(path, source), _local(path, target))
        return diagram

    def block(self, path: str, component: Component) -> FMUBlock:
        """The fmu block of the component of path ``path``."""
        file, md = self.descriptions[path]
        steps = self.steps
        step = steps.get(path) or (min(map(float, steps.values())) if steps else None)
        at = f"{self.where}:{component.line}"
        if step is None:
            raise fail(
                at,
                f"component {path!r}: no FMU of the package gives a "
                "DefaultExperiment stepSize, so blocks has no communication step to use",
            )
        mine = {
            key[len(path) + 1 :]: value
            for key, value in self.overrides.items()
            if _owner(key, self.descriptions) == path
        }
        start_values, notes = _start_values(component, md, mine, path)
        self.warnings += [f"{self.where}:{line}: warning: {text}" for line, text in notes]
        implementation = {"any": "auto"}.get(component.implementation, component.implementation)
        try:
            block = FMUBlock(
                str(file),
                dt=float(step),
                inputs=self.ports.inputs(path),
                outputs=self.ports.outputs(path),
                start_values=start_values,
                interface=implementation,
            )
        except DiagramError as exc:
            raise fail(at, f"component {path!r}: {exc}") from exc
        self.locations[path] = at
        return block


def _port(end: str) -> str:
    """The port of ``element.port``."""
    return end.rpartition(".")[2]


def _local(path: str, end: str) -> str:
    """``element.port`` (an element by its path) as named in the level ``path``."""
    return end[len(path) + 1 :] if path else end


def _owner(key: str, components: Mapping[str, Any]) -> str | None:
    """The component of ``--set COMPONENT.VARIABLE`` (components by path, the longest that
    fits: ``controller.impedance.M``), or None."""
    fits = [name for name in components if key.startswith(name + ".")]
    return max(fits, key=len, default=None)


def _connector_problems(
    component: Component, md: ModelDescription, member: str, where: str, path: str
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
                    f"ssd:Connector {connector.name!r} of component {path!r} is not a "
                    f"variable of {member}",
                    _CONNECTORS,
                )
            )
        elif connector.kind not in _kinds(variable.causality):
            found.append(
                problem(
                    at,
                    f"ssd:Connector {connector.name!r} of component {path!r} has kind "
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

    A nested system's own connectors are ports too, of the subsystem it becomes: each
    connector is one key, ``(system path, connector)``, whether a connection outside the
    system or inside it names it, so that the ports outside and inside are split alike.
    An input of a nested system is a port if something drives it and it drives something
    inside; an output, if something inside drives it.
    Elements are named by their path (``controller.impedance``).
    """

    def __init__(self, structure: SystemStructure) -> None:
        self.driver: dict[Key, Key] = {}
        #: each driven connector -> the level its connection is written in, and whether its
        #: source and its target are that level's own connectors
        self.written: dict[Key, tuple[str, bool, bool]] = {}
        for path, level in structure.levels():
            for c in level.connections:
                target = (_join(path, c.target_element) or path, c.target_connector)
                self.driver[target] = (_join(path, c.source_element) or path, c.source_connector)
                self.written[target] = (path, not c.source_element, not c.target_element)
        self._keep_live_system_connectors(
            {
                (path, c.name): c.kind
                for path, level in structure.levels()[1:]
                for c in level.connectors
            }
        )
        self.groups: dict[Key, tuple[Key, ...]] = {}  # each connector -> its port's connectors
        self.names: dict[tuple[Key, ...], str] = {}
        self.kinds: dict[tuple[Key, ...], str] = {}  # input or output
        for path, level in structure.levels():
            for component in level.components:
                self._group_connectors(_join(path, component.name), component.connectors, True)
            for system in level.systems:
                self._group_connectors(_join(path, system.name), system.connectors, False)
        self._split_until_wired()

    def _keep_live_system_connectors(self, own: dict[Key, str]) -> None:
        """Drop the connections into or out of a nested system's own connector (``own``: its
        kind) that is not driven, or is an input that drives nothing inside (the inputs it
        would feed then keep their start values, 5.2.1). An output that is driven is kept
        even where nothing outside reads it: it may be recorded."""
        while True:
            sources = set(self.driver.values())
            dead = {
                key
                for key, kind in own.items()
                if key not in self.driver or (kind == "input" and key not in sources)
            }
            gone = [t for t, s in self.driver.items() if t in dead or s in dead]
            if not gone:
                return
            for target in gone:
                del self.driver[target], self.written[target]

    def _group_connectors(
        self, element: str, connectors: list[Connector], every_output: bool
    ) -> None:
        """The ports of ``element``: its outputs (all of them, or those driven), its inputs
        that are driven."""
        for kind in ("input", "output"):
            names = [
                c.name
                for c in connectors
                if c.kind == kind
                and ((kind == "output" and every_output) or (element, c.name) in self.driver)
            ]
            for base, members in _by_base(names).items():
                self._group(element, base, members, kind)

    def _group(self, element: str, base: str, names: list[str], kind: str) -> None:
        keys = tuple((element, n) for n in names)
        for key in keys:
            self.groups[key] = keys
        self.names[keys] = port_name(base)
        self.kinds[keys] = kind

    def _split(self, keys: tuple[Key, ...]) -> bool:
        if len(keys) == 1:
            return False
        del self.names[keys]
        kind = self.kinds.pop(keys)
        for key in keys:
            self._group(key[0], key[1], [key[1]], kind)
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

    def _ports(self, element: str, kind: str) -> dict[str, list[str]]:
        ports: dict[str, list[str]] = {}
        for keys, name in self.names.items():
            if keys[0][0] == element and self.kinds[keys] == kind:
                if name in ports:
                    raise DiagramError(
                        f"component {element!r}: connectors {', '.join(k[1] for k in keys)} and "
                        f"{', '.join(ports[name])} would both be port {name!r}"
                    )
                ports[name] = [k[1] for k in keys]
        return ports

    def inputs(self, element: str) -> dict[str, list[str]]:
        """The input ports of element ``element`` (a path): port name -> connectors."""
        return self._ports(element, "input")

    def outputs(self, element: str) -> dict[str, list[str]]:
        """The output ports of element ``element`` (a path): port name -> connectors."""
        return self._ports(element, "output")

    def port_of(self, key: Key) -> str | None:
        """``element.port`` holding connector ``key``, or None if it is no port."""
        keys = self.groups.get(key)
        return f"{key[0]}.{self.names[keys]}" if keys else None

    def wires(self) -> list[tuple[str, str]]:
        """``(source, target)`` endpoints, one per input port (of a component, or of a
        nested system, outside it or inside it), by path."""
        return [(s, t) for s, t, _ in self.written_wires()]

    def written_wires(self) -> list[tuple[str, str, tuple[str, bool, bool]]]:
        """``(source, target, where)`` per input port, ``where`` as :attr:`written` says."""
        return [
            (self.port_of(self.driver[keys[0]]), f"{keys[0][0]}.{name}", self.written[keys[0]])
            for keys, name in self.names.items()
            if keys[0] in self.driver
        ]


def _join(path: str, name: str) -> str:
    """``name`` inside the level ``path`` (``""``: the level itself, for a system's own)."""
    return f"{path}.{name}" if path and name else path or name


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
    component: Component, md: ModelDescription, overrides: Mapping[str, Any], path: str
) -> tuple[dict[str, Any], list[tuple[int, str]]]:
    """The component's bound values that the FMU can take, and notes on those it cannot;
    ``overrides`` (its variable -> ``--set``'s value) over them.

    A value for a name the FMU does not have is ignored (SSP 1.0, 5.2.3); so is
    one for a variable that is not a parameter or input (calculated, constant),
    with a note. ``path`` names the component in the notes.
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
                    f"component {path!r}: {parameter.name!r} (causality "
                    f"{variable.causality}) cannot take a start value; its binding is ignored",
                )
            )
            continue
        values[parameter.name] = parameter.value
    for variable, value in overrides.items():
        values[variable] = _override_value(value)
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
        for path, _component in structure.all_components():
            recorded.update(dict.fromkeys(f"{path}.{p}" for p in ports.outputs(path)))
    owners = {
        **{_join(p, s.name): s for p, level in structure.levels() for s in level.systems},
        **dict(structure.all_components()),
    }
    for signal in structure.recorded or ():
        owner = owners.get(signal.element)  # a component, or a nested system (its outputs)
        names = [c.name for c in owner.connectors if c.kind == "output"] if owner else []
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
