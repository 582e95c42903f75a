"""modelDescription.xml (FMI 2.0 and 3.0) and sources/buildDescription.xml of an exported FMU.

Written from :class:`~fmu.export.variables.ExportVariable` rows with the
standard library's XML writer, which escapes markup. Each output declares the
inputs it depends on directly, as the traced program reads them
(``dependencies=""`` for none), so importers see an algebraic loop through the
FMU only where there is one. What XML cannot hold (a control character in a
name or a description) and variable names that break FMI's naming convention
are refused with an :class:`~fmu.errors.FMUExportError` naming the element and
attribute, before anything is compiled.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

from fmu.errors import FMUExportError
from fmu.export.variables import BASE_UNITS, ExportVariable, fmi_unit
from fmu.names import LISTED, name_problems, xml_text_problem


@dataclass(frozen=True)
class ModelInfo:
    """What the model description says about the model as a whole."""

    model_name: str
    model_identifier: str
    guid: str
    description: str
    step_size: float
    generation_tool: str = "blocks fmu export"


def model_description_xml(
    info: ModelInfo,
    variables: Sequence[ExportVariable],
    sources: Sequence[str],
    fmi_version: str,
    dependencies: dict[int, list[int]] | None = None,
) -> str:
    """The text of modelDescription.xml for FMI ``fmi_version`` ("2.0" or "3.0")."""
    fmi3 = fmi_version.startswith("3")
    convention = "flat" if fmi3 else "structured"
    for v in variables:
        for what in ("name", "unit", "description"):
            problem = xml_text_problem(getattr(v, what))
            if problem:
                raise FMUExportError(
                    f"modelDescription.xml: variable {v.name!r}: its {what} "
                    f"{getattr(v, what)!r} {problem}"
                )
    problems = name_problems((v.name for v in variables), convention)
    if problems:
        listed = "; ".join(problems[:LISTED]) + (" ..." if len(problems) > LISTED else "")
        raise FMUExportError(f"modelDescription.xml: {listed}")
    root = ET.Element("fmiModelDescription")
    root.set("fmiVersion", "3.0" if fmi3 else "2.0")
    root.set("modelName", info.model_name)
    root.set("instantiationToken" if fmi3 else "guid", info.guid)
    root.set("description", info.description)
    root.set("generationTool", info.generation_tool)
    root.set("variableNamingConvention", convention)
    if not fmi3:
        root.set("numberOfEventIndicators", "0")
    cs = ET.SubElement(root, "CoSimulation")
    cs.set("modelIdentifier", info.model_identifier)
    cs.set("canHandleVariableCommunicationStepSize", "true")
    if fmi3:
        cs.set("canReturnEarlyAfterIntermediateUpdate", "false")
    else:
        files = ET.SubElement(cs, "SourceFiles")
        for name in sources:
            ET.SubElement(files, "File").set("name", name)
    units = sorted({fmi_unit(v.unit) for v in variables if v.unit})
    if units:
        definitions = ET.SubElement(root, "UnitDefinitions")
        for unit in units:
            element = ET.SubElement(definitions, "Unit", name=unit)
            base = BASE_UNITS.get(unit)
            if base:
                ET.SubElement(element, "BaseUnit", {k: str(e) for k, e in base.items()})
    experiment = ET.SubElement(root, "DefaultExperiment")
    experiment.set("startTime", "0")
    experiment.set("stepSize", repr(float(info.step_size)))
    model_variables = ET.SubElement(root, "ModelVariables")
    if fmi3:  # FMI 3.0 requires the independent variable to be declared
        time_vr = max(v.value_reference for v in variables) + 1
        ET.SubElement(
            model_variables,
            "Float64",
            name="time",
            valueReference=str(time_vr),
            causality="independent",
            variability="continuous",
            description="simulation time",
        )
    for v in variables:
        _variable(model_variables, v, fmi3)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [(i, v) for i, v in enumerate(variables, start=1) if v.causality == "output"]
    index_of = {v.value_reference: i for i, v in enumerate(variables, start=1)}
    depends = dependencies or {}
    if fmi3:
        for _, v in outputs:
            ET.SubElement(
                structure,
                "Output",
                valueReference=str(v.value_reference),
                **_deps(depends.get(v.value_reference, [])),
            )
        for _, v in outputs:
            ET.SubElement(structure, "InitialUnknown", valueReference=str(v.value_reference))
    else:
        section = ET.SubElement(structure, "Outputs")
        for i, v in outputs:
            ET.SubElement(
                section,
                "Unknown",
                index=str(i),
                **_deps([index_of[r] for r in depends.get(v.value_reference, [])]),
            )
        section = ET.SubElement(structure, "InitialUnknowns")
        for i, _ in outputs:
            ET.SubElement(section, "Unknown", index=str(i))
    return _document(root, "modelDescription.xml")


def _document(root: ET.Element, file: str) -> str:
    """The text of the XML document ``root``; FMUExportError where XML cannot hold a value."""
    for element in root.iter():
        for key, value in element.attrib.items():
            problem = xml_text_problem(value)
            if problem:
                owner = element.get("name")
                what = f" name={owner!r}" if owner is not None and key != "name" else ""
                raise FMUExportError(
                    f"{file}: <{element.tag}{what}> attribute {key} {value!r} {problem}"
                )
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _deps(indices: Sequence[int]) -> dict[str, str]:
    return {"dependencies": " ".join(str(i) for i in indices)}


def _literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _variable(parent: ET.Element, v: ExportVariable, fmi3: bool) -> None:
    attributes = {"name": v.name, "valueReference": str(v.value_reference)}
    if v.description:
        attributes["description"] = v.description
    attributes["causality"] = v.causality
    attributes["variability"] = v.variability
    if v.initial:
        attributes["initial"] = v.initial
    typed: dict[str, str] = {}
    if v.unit and v.kind == "Real":
        typed["unit"] = fmi_unit(v.unit)
    if v.start is not None:
        typed["start"] = _literal(v.start)
    if fmi3:
        tag = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}[v.kind]
        ET.SubElement(parent, tag, {**attributes, **typed})
    else:
        element = ET.SubElement(parent, "ScalarVariable", attributes)
        ET.SubElement(element, v.kind, typed)


def build_description_xml(model_identifier: str, sources: Sequence[str]) -> str:
    """sources/buildDescription.xml: how to compile the shipped sources (FMI 3.0 format)."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(config, "Library", name="m")
    return _document(root, "buildDescription.xml")
