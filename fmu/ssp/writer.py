"""Writing a diagram as an SSP 1.0 package: ``SystemStructure.ssd`` and one FMU per component.

:func:`export_ssp` cuts the diagram into components (:mod:`fmu.ssp.components`),
exports each as an FMU, and writes the SSD: one ``ssd:System`` whose
``ssd:Elements`` are the components (``resources/<name>.fmu``), each with its
``ssd:Connectors`` (inputs, outputs and parameters, typed, with units) and an
inline ``ssv:ParameterSet`` binding every FMU parameter to its value in the
diagram; ``ssd:Connections`` for the diagram's connections between components
(one per scalar, output to input); ``ssd:Units``; ``ssd:DefaultExperiment``
from the duration; and blocks's annotation of the recorded signals. Each
subsystem of the diagram is a ``ssd:System`` nested in the system of the level
it is written in: its interface ports are its own connectors, its blocks its
components (``resources/controller.impedance.fmu``), the wires through its
border connections to its own connectors (SSP 1.0, 5.3).
"""

from __future__ import annotations

import os
import re
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from lxml import etree

from blocks import __version__
from blocks.engine.diagram import Diagram, Endpoint, parse_endpoint
from blocks.engine.scoped_names import split_last
from blocks.engine.subsystem import SubsystemNode, signal_end
from fmu.export import shown
from fmu.export.staging import staged
from fmu.names import xml_text_problem
from fmu.ssp.components import ComponentPlan, partition, plan_component, recorded_signals
from fmu.ssp.errors import SSPExportError
from fmu.ssp.model import (
    BASE_UNITS,
    Component,
    Connection,
    Connector,
    Parameter,
    RecordedSignal,
    System,
    SystemStructure,
    Unit,
)
from fmu.ssp.namespaces import BLOCKS, DEFAULT_SSD, PREFIXES, RECORD_ANNOTATION, q

_ELEMENT = re.compile(r"\[\d+\]$")


def export_ssp(
    diagram: Diagram,
    path: str | os.PathLike,
    *,
    duration: float,
    groups: Mapping[str, Sequence[str]] | None = None,
    fmi_version: str = "2.0",
) -> Path:
    """Write ``diagram`` as the SSP package ``path`` (atomically); returns the path.

    ``duration`` (s) is the default experiment's stop time; ``groups`` maps a
    component name to the blocks it holds (each other block is a component of
    its own name). The FMUs are native FMI ``fmi_version`` co-simulation FMUs.
    """
    if not duration > 0:
        raise SSPExportError(f"the duration must be positive, got {duration!r}")
    for what, text in (("name", diagram.name), ("description", diagram.description)):
        problem = xml_text_problem(str(text))
        if problem:  # it becomes the SSD's name and description
            raise SSPExportError(f"the diagram's {what} {shown(text)} {problem}")
    target = Path(path)
    with tempfile.TemporaryDirectory(prefix="blocks-ssp-export-") as work:
        folder = Path(work)
        plans = [
            plan_component(diagram, name, blocks, folder, fmi_version)
            for name, blocks in partition(diagram, groups or {}).items()
        ]
        structure = system_structure(diagram, plans, duration)
        write_package(target, ssd_xml(structure), {f"resources/{p.name}.fmu": p.fmu for p in plans})
    return target


def system_structure(
    diagram: Diagram, plans: list[ComponentPlan], duration: float
) -> SystemStructure:
    """The :class:`SystemStructure` of the diagram cut into ``plans``: a system per level of
    the diagram (its top, and each subsystem instance that no group holds), each with the
    components of its blocks, the systems of its subsystems and the connections written in
    it; a subsystem's interface ports are its system's own connectors."""
    outputs, inputs = {}, {}
    for plan in plans:
        kinds = {c.name: c.kind for c in plan.connectors}
        for variable, end in plan.endpoints.items():
            (outputs if kinds.get(variable) == "output" else inputs)[end] = (plan.name, variable)
    structure = SystemStructure(
        name=diagram.name,
        system=diagram.name,
        description=diagram.description,
        start_time=0.0,
        stop_time=float(duration),
        generation_tool=f"blocks {__version__}",
        recorded=[],
    )
    for plan in plans:
        for name, unit in plan.units.items():
            structure.units.setdefault(name, unit)
    levels = _Levels(diagram, plans, outputs, inputs, set(structure.units))
    top = levels.fill(levels.top, structure)
    used = {c.unit for p in plans for c in p.connectors if c.unit}
    used |= {c.unit for _, level in structure.levels()[1:] for c in level.connectors if c.unit}
    structure.units = {n: u for n, u in sorted(structure.units.items()) if n in used}
    for signal in recorded_signals(diagram):
        owner, port = split_last(signal)
        node = top.find(owner) if owner in levels.systems else None
        if node is not None and port in node.outputs:  # a nested system's output
            structure.recorded.append(RecordedSignal(owner, port))
            continue
        end = signal_end(diagram, parse_endpoint(signal))  # scoped, or a subsystem's output
        element, variable = levels.lookup(outputs, (end.block, end.port, 1), "output")
        structure.recorded.append(RecordedSignal(element, _ELEMENT.sub("", variable)))
    return structure


class _Levels:
    """The levels of a diagram as SSP systems: which subsystem instances are systems, and
    the components and connections of each."""

    def __init__(
        self,
        diagram: Diagram,
        plans: list[ComponentPlan],
        outputs: dict[tuple[str, str, int], tuple[str, str]],
        inputs: dict[tuple[str, str, int], tuple[str, str]],
        units: set[str],
    ) -> None:
        self.diagram, self.outputs, self.inputs, self.units = diagram, outputs, inputs, units
        self.owner = {block: plan.name for plan in plans for block in plan.blocks}
        self.plans = plans
        self.top = diagram.hierarchy or SubsystemNode("", diagram, blocks=list(diagram.blocks))
        #: the instances that are systems: all but those that a group of a level around
        #: them holds whole (inside that component's FMU)
        self.systems = {
            node.path
            for node in self.top.walk()
            if node.subsystem is not None and not any(_holds(p, node) for p in plans)
        }

    def fill(self, node: SubsystemNode, level: System | SystemStructure) -> SubsystemNode:
        """Put the level ``node`` of the diagram into ``level``: its components, its systems
        (recursively), its connections and, for a nested system, its own connectors."""
        prefix = f"{node.path}." if node.path else ""
        for plan in self.plans:
            if plan.name.rpartition(".")[0] == node.path:
                level.components.append(
                    Component(
                        plan.name[len(prefix) :],
                        f"resources/{plan.name}.fmu",
                        list(plan.connectors),
                        list(plan.parameters),
                        description=plan.description,
                    )
                )
        for name, child in node.children.items():
            if child.path in self.systems:
                nested = System(
                    name, self._connectors(child), description=child.diagram.description
                )
                self.fill(child, nested)
                level.systems.append(nested)
        written = node.diagram
        for wire in written.connections:
            source, target = wire.source, wire.target
            if not (self._drawn(node, source.block) and self._drawn(node, target.block)):
                continue  # into a recorder
            if self._inside_one_component(node, source, target):
                continue
            width = written.blocks[source.block].output_port(source.port).width
            for i in range(1, width + 1):
                (start,) = self._ends(node, source, i, output=True)
                for end in self._ends(node, target, i, output=False):
                    level.connections.append(Connection(*start, *end))
        if node.path in self.systems:
            subsystem = node.subsystem
            for port in subsystem.input_ports:
                for inner in subsystem.inputs[port.name]:
                    for i in range(1, port.width + 1):
                        for end in self._ends(node, inner, i, output=False):
                            level.connections.append(Connection("", f"{port.name}[{i}]", *end))
            for port in subsystem.output_ports:
                inner = parse_endpoint(subsystem.outputs[port.name])
                for i in range(1, port.width + 1):
                    (start,) = self._ends(node, inner, i, output=True)
                    level.connections.append(Connection(*start, "", f"{port.name}[{i}]"))
        return node

    def _connectors(self, node: SubsystemNode) -> list[Connector]:
        """A nested system's own connectors: its interface ports, one per component."""
        found = []
        for kind, ports in (("input", node.inputs), ("output", node.outputs)):
            for port in ports.values():
                unit = port.unit if port.unit in self.units else None
                found += [
                    Connector(f"{port.name}[{i}]", kind, "Real", unit)
                    for i in range(1, port.width + 1)
                ]
        return found

    def _inside_one_component(self, node: SubsystemNode, source: Endpoint, target: Endpoint):
        """Whether the wire ``source -> target`` of the level ``node`` runs inside the FMU of
        one component (a group's), where the SSD does not show it."""
        owners = []
        for end, output in ((source, True), (target, False)):
            child = node.children.get(end.block)
            if child is not None and child.path in self.systems:
                return False
            if child is not None:
                flats = (child.outputs if output else child.inputs)[end.port].flat
            else:
                flats = (Endpoint(_join(node.path, end.block), end.port),)
            owners += [self.owner.get(flat.block) for flat in flats]
        return len(set(owners)) == 1

    def _drawn(self, node: SubsystemNode, block: str) -> bool:
        """Whether ``block`` of the level ``node`` is an element (not a recorder)."""
        return block in node.children or _join(node.path, block) in self.owner

    def _ends(
        self, node: SubsystemNode, end: Endpoint, i: int, *, output: bool
    ) -> list[tuple[str, str]]:
        """The (element, connector) pairs that component ``i`` of the port ``end`` (named
        at the level ``node``) is in the level's system: a nested system's connector, or
        the variables of the components that hold the flat ports it stands for."""
        child = node.children.get(end.block)
        if child is not None and child.path in self.systems:
            return [(end.block, f"{end.port}[{i}]")]
        if child is not None:  # an instance held by one component: its inner ports
            ports = child.outputs if output else child.inputs
            flats = ports[end.port].flat
        elif "." in end.block:
            raise SSPExportError(
                f"subsystem {node.path or node.diagram.name!r}: {end} names a port inside "
                f"subsystem {end.block.split('.')[0]!r}; an SSP system reaches only the "
                "connectors of the systems in it"
            )
        else:
            flats = (Endpoint(_join(node.path, end.block), end.port),)
        prefix = f"{node.path}." if node.path else ""
        table = self.outputs if output else self.inputs
        what = "output" if output else "input"
        found = []
        for flat in flats:
            element, variable = self.lookup(table, (flat.block, flat.port, i), what)
            found.append((element[len(prefix) :], variable))
        return found

    def lookup(
        self, table: dict[tuple[str, str, int], tuple[str, str]], end: tuple[str, str, int], what
    ) -> tuple[str, str]:
        return _lookup(table, end, self.owner, what)


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def _holds(plan: ComponentPlan, node: SubsystemNode) -> bool:
    """Whether the component ``plan``, of a level around the instance ``node``, holds it."""
    level = plan.name.rpartition(".")[0]
    around = not level or node.path.startswith(level + ".")
    return around and set(node.all_blocks()) <= set(plan.blocks)


def _lookup(
    table: dict[tuple[str, str, int], tuple[str, str]],
    end: tuple[str, str, int],
    owner: dict[str, str],
    what: str,
) -> tuple[str, str]:
    found = table.get(end)
    if found is None:
        block, port, i = end
        raise SSPExportError(
            f"component {owner.get(block, block)!r}: its FMU has no {what} variable for "
            f"{block}.{port}[{i}]"
        )
    return found


# -- XML ----------------------------------------------------------------------------------------


def ssd_xml(structure: SystemStructure) -> bytes:
    """``SystemStructure.ssd`` of ``structure``, SSP 1.0, UTF-8."""
    nsmap = {k: PREFIXES[k] for k in ("ssd", "ssc", "ssv")}
    root = etree.Element(
        q("ssd", "SystemStructureDescription"), nsmap=nsmap, version="1.0", name=structure.name
    )
    if structure.description:
        root.set("description", structure.description)
    if structure.generation_tool:
        root.set("generationTool", structure.generation_tool)
    system = etree.SubElement(root, q("ssd", "System"), name=structure.system)
    _system_body(system, structure)
    if structure.units:
        units = etree.SubElement(root, q("ssd", "Units"))
        for unit in structure.units.values():
            _unit(units, unit)
    experiment = etree.SubElement(root, q("ssd", "DefaultExperiment"))
    if structure.start_time is not None:
        experiment.set("startTime", _number(structure.start_time))
    if structure.stop_time is not None:
        experiment.set("stopTime", _number(structure.stop_time))
    if structure.recorded is not None:
        annotations = etree.SubElement(root, q("ssd", "Annotations"))
        annotation = etree.SubElement(annotations, q("ssc", "Annotation"), type=RECORD_ANNOTATION)
        record = etree.SubElement(annotation, f"{{{BLOCKS}}}Record", nsmap={"blocks": BLOCKS})
        for signal in structure.recorded:
            etree.SubElement(
                record, f"{{{BLOCKS}}}Signal", element=signal.element, connector=signal.connector
            )
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _system_body(system: etree._Element, level: System | SystemStructure) -> None:
    """The elements and connections of a system (its own connectors first, if nested)."""
    if isinstance(level, System) and level.connectors:
        _connectors(system, level.connectors)
    elements = etree.SubElement(system, q("ssd", "Elements"))
    for component in level.components:
        _component(elements, component)
    for nested in level.systems:
        inner = etree.SubElement(elements, q("ssd", "System"), name=nested.name)
        if nested.description:
            inner.set("description", nested.description)
        _system_body(inner, nested)
    if level.connections:
        connections = etree.SubElement(system, q("ssd", "Connections"))
        for c in level.connections:
            connection = etree.SubElement(connections, q("ssd", "Connection"))
            if c.source_element:  # none: the connector is the system's own (5.3.2)
                connection.set("startElement", c.source_element)
            connection.set("startConnector", c.source_connector)
            if c.target_element:
                connection.set("endElement", c.target_element)
            connection.set("endConnector", c.target_connector)


def _connectors(parent: etree._Element, connectors: list[Connector]) -> None:
    holder = etree.SubElement(parent, q("ssd", "Connectors"))
    for c in connectors:
        connector = etree.SubElement(holder, q("ssd", "Connector"), name=c.name, kind=c.kind)
        if c.type:
            typed = etree.SubElement(connector, q("ssc", c.type))
            if c.unit and c.type == "Real":
                typed.set("unit", c.unit)


def _component(parent: etree._Element, component: Component) -> None:
    element = etree.SubElement(
        parent,
        q("ssd", "Component"),
        name=component.name,
        type=component.type,
        source=component.source,
    )
    if component.description:
        element.set("description", component.description)
    if component.connectors:
        _connectors(element, component.connectors)
    if component.parameters:
        bindings = etree.SubElement(element, q("ssd", "ParameterBindings"))
        binding = etree.SubElement(bindings, q("ssd", "ParameterBinding"))
        values = etree.SubElement(binding, q("ssd", "ParameterValues"))
        parameter_set = etree.SubElement(
            values, q("ssv", "ParameterSet"), version="1.0", name=component.name
        )
        parameters = etree.SubElement(parameter_set, q("ssv", "Parameters"))
        for p in component.parameters:
            _parameter(parameters, p)


def _parameter(parent: etree._Element, parameter: Parameter) -> None:
    element = etree.SubElement(parent, q("ssv", "Parameter"), name=parameter.name)
    value = parameter.value
    if parameter.type == "Boolean":
        text = "true" if value else "false"
    elif parameter.type == "Real":
        text = _number(float(value))
    else:
        text = str(value)
    etree.SubElement(element, q("ssv", parameter.type), value=text)


def _unit(parent: etree._Element, unit: Unit) -> None:
    element = etree.SubElement(parent, q("ssc", "Unit"), name=unit.name)
    base = etree.SubElement(element, q("ssc", "BaseUnit"))
    for name, exponent in zip(BASE_UNITS, unit.exponents, strict=True):
        if exponent:
            base.set(name, str(exponent))
    if unit.factor != 1.0:
        base.set("factor", _number(unit.factor))
    if unit.offset != 0.0:
        base.set("offset", _number(unit.offset))


def _number(value: float) -> str:
    """A double as xs:double text that reads back to the same bits (``repr``; INF, NaN)."""
    if value != value:
        return "NaN"
    if value in (float("inf"), float("-inf")):
        return "INF" if value > 0 else "-INF"
    return repr(float(value))


# -- the archive --------------------------------------------------------------------------------


def write_package(path: Path, ssd: bytes, files: Mapping[str, Path]) -> None:
    """Zip ``SystemStructure.ssd`` and ``files`` (member -> file) into ``path``, atomically.

    Deflate for the SSD, stored for the FMUs (zips already); both are methods
    SSP 1.0 allows (3), and neither needs a zip version above 2.0.
    """
    with staged(path) as staging, zipfile.ZipFile(staging, "w") as archive:
        archive.writestr(DEFAULT_SSD, ssd, compress_type=zipfile.ZIP_DEFLATED)
        for member, file in files.items():
            archive.write(file, member, compress_type=zipfile.ZIP_STORED)
