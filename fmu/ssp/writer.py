"""Writing a diagram as an SSP 1.0 package: ``SystemStructure.ssd`` and one FMU per component.

:func:`export_ssp` cuts the diagram into components (:mod:`fmu.ssp.components`),
exports each as an FMU, and writes the SSD: one ``ssd:System`` whose
``ssd:Elements`` are the components (``resources/<name>.fmu``), each with its
``ssd:Connectors`` (inputs, outputs and parameters, typed, with units) and an
inline ``ssv:ParameterSet`` binding every FMU parameter to its value in the
diagram; ``ssd:Connections`` for the diagram's connections between components
(one per scalar, output to input); ``ssd:Units``; ``ssd:DefaultExperiment``
from the duration; and blocks's annotation of the recorded signals.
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
from blocks.engine.diagram import Diagram, parse_endpoint
from blocks.engine.subsystem import signal_end
from fmu.export import shown
from fmu.export.staging import staged
from fmu.names import xml_text_problem
from fmu.ssp.components import ComponentPlan, partition, plan_component, recorded_signals
from fmu.ssp.errors import SSPExportError
from fmu.ssp.model import (
    BASE_UNITS,
    Component,
    Connection,
    Parameter,
    RecordedSignal,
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
    """The :class:`SystemStructure` of the diagram cut into ``plans``."""
    outputs, inputs, owner = {}, {}, {}
    for plan in plans:
        kinds = {c.name: c.kind for c in plan.connectors}
        for variable, end in plan.endpoints.items():
            (outputs if kinds.get(variable) == "output" else inputs)[end] = (plan.name, variable)
        owner.update(dict.fromkeys(plan.blocks, plan.name))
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
        structure.components.append(
            Component(
                plan.name,
                f"resources/{plan.name}.fmu",
                list(plan.connectors),
                list(plan.parameters),
                description=plan.description,
            )
        )
        for name, unit in plan.units.items():
            structure.units.setdefault(name, unit)
    used = {c.unit for p in plans for c in p.connectors if c.unit}
    structure.units = {n: u for n, u in sorted(structure.units.items()) if n in used}
    for wire in diagram.connections:
        source, target = wire.source, wire.target
        if target.block not in owner or owner[source.block] == owner[target.block]:
            continue  # into a recorder, or inside one component's FMU
        width = diagram.blocks[source.block].output_port(source.port).width
        for i in range(1, width + 1):
            start = _lookup(outputs, (source.block, source.port, i), owner, "output")
            end = _lookup(inputs, (target.block, target.port, i), owner, "input")
            structure.connections.append(Connection(*start, *end))
    for signal in recorded_signals(diagram):
        end = signal_end(diagram, parse_endpoint(signal))  # scoped, or a subsystem's output
        element, variable = _lookup(outputs, (end.block, end.port, 1), owner, "output")
        structure.recorded.append(RecordedSignal(element, _ELEMENT.sub("", variable)))
    return structure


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
    elements = etree.SubElement(system, q("ssd", "Elements"))
    for component in structure.components:
        _component(elements, component)
    if structure.connections:
        connections = etree.SubElement(system, q("ssd", "Connections"))
        for c in structure.connections:
            etree.SubElement(
                connections,
                q("ssd", "Connection"),
                startElement=c.source_element,
                startConnector=c.source_connector,
                endElement=c.target_element,
                endConnector=c.target_connector,
            )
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
        connectors = etree.SubElement(element, q("ssd", "Connectors"))
        for c in component.connectors:
            connector = etree.SubElement(
                connectors, q("ssd", "Connector"), name=c.name, kind=c.kind
            )
            if c.type:
                typed = etree.SubElement(connector, q("ssc", c.type))
                if c.unit and c.type == "Real":
                    typed.set("unit", c.unit)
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
