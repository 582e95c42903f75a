"""A diagram cut into SSP components: which blocks each FMU holds, and its connectors.

Every block but the recorders is one component FMU named after it (a block
inside a subsystem by its scoped name, ``controller.impedance``); a ``--group
NAME=a,b,c`` makes blocks a, b, c (or all the blocks of a subsystem named
there) one component NAME, the connections among them inside the FMU. Each is planned once with
:func:`fmu.export.interface` and compiled from that plan with
:func:`fmu.export.write_fmu` (what ``export_fmu`` and ``export_group_fmu``
do). Recorders are not components: what they record is written as blocks's
record annotation.

Each FMU's variables become the component's connectors: their names, kinds,
types, units and start values come from the FMU's own model description (what
a host will load); where each input and output sits in the diagram
(``block.port`` and component) comes from the same plan.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from fmpy.model_description import ModelDescription

from blocks.engine.diagram import Diagram
from fmu.description import load_description
from fmu.ssp.errors import SSPExportError
from fmu.ssp.model import BASE_UNITS, Connector, Parameter, Unit, Value

#: FMI variable types by the SSP type element that stands for them (SSP 1.0, 4.5.1).
_SSP_TYPES = {
    "Real": "Real",
    "Float64": "Real",
    "Float32": "Real",
    "Boolean": "Boolean",
    "String": "String",
    **{
        t: "Integer"
        for t in ("Integer", "Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32")
    },
}
#: A component name: what an fmu block may be called, so that the package imports again.
_NAME = re.compile(r"[A-Za-z_]\w*")

Endpoint = tuple[str, str, int]  # (block, port, 1-based component)


@dataclass
class ComponentPlan:
    """One component: its name, its blocks, its FMU and what the FMU shows the outside.

    ``endpoints`` maps each input and output variable to its place in the
    diagram; ``units`` holds the definitions of the units the connectors use.
    """

    name: str
    blocks: list[str]
    fmu: Path
    connectors: list[Connector] = field(default_factory=list)
    parameters: list[Parameter] = field(default_factory=list)
    endpoints: dict[str, Endpoint] = field(default_factory=dict)
    units: dict[str, Unit] = field(default_factory=dict)
    description: str = ""


def partition(diagram: Diagram, groups: Mapping[str, Sequence[str]]) -> dict[str, list[str]]:
    """Component path -> its blocks, in diagram order; SSPExportError for a wrong grouping.

    A block alone is the component of its (scoped) name. A group's members are blocks, or
    subsystem instances (all the blocks inside), written at one level of the diagram: the
    group is a component of that level's system, ``NAME`` there (``controller.NAME`` for
    blocks of the subsystem ``controller``).
    """
    recorders = set(diagram.recorders())
    blocks = [n for n in diagram.blocks if n not in recorders]
    hierarchy = diagram.hierarchy
    owner: dict[str, str] = {}
    for group, members in groups.items():
        where = f"--group {group}"
        if not _NAME.fullmatch(group):
            raise SSPExportError(f"{where}: the name must be an identifier")
        if not members:
            raise SSPExportError(f"{where}: names no block")
        levels: dict[str, str] = {}
        chosen: list[str] = []
        for member in members:
            if member in recorders:
                raise SSPExportError(f"{where}: {member!r} is a recorder, not a component")
            instance = hierarchy.find(member) if hierarchy is not None and member else None
            if member in diagram.blocks:
                chosen.append(member)
            elif instance is not None and instance.subsystem is not None:
                chosen += instance.all_blocks()
            else:
                raise SSPExportError(
                    f"{where}: the diagram has no block {member!r}; its blocks are "
                    + ", ".join(blocks)
                    + (f"; its subsystems {', '.join(_instances(diagram))}" if hierarchy else "")
                )
            levels[member] = member.rpartition(".")[0]
        if len(set(levels.values())) > 1:
            listing = ", ".join(f"{m} ({lv or 'the top'})" for m, lv in levels.items())
            raise SSPExportError(
                f"{where}: a component is made of blocks written at one level of the diagram; "
                f"these are at several: {listing}"
            )
        level = next(iter(levels.values()))
        path = f"{level}.{group}" if level else group
        clash = path in diagram.blocks or path in _instances(diagram)
        if clash and path not in members:
            raise SSPExportError(f"{where}: the name is that of another block of the diagram")
        for block in chosen:
            if block in owner:
                raise SSPExportError(f"{where}: block {block!r} is in group {owner[block]!r}")
            owner[block] = path
    components: dict[str, list[str]] = {}
    for block in blocks:
        components.setdefault(owner.get(block, block), []).append(block)
    return components


def _instances(diagram: Diagram) -> list[str]:
    """The scoped names of the diagram's subsystem instances."""
    if diagram.hierarchy is None:
        return []
    return [n.path for n in diagram.hierarchy.walk() if n.subsystem is not None]


def plan_component(
    diagram: Diagram, name: str, blocks: list[str], folder: Path, fmi_version: str
) -> ComponentPlan:
    """Export the component's FMU into ``folder`` and read its connectors from it."""
    from fmu.export import interface, write_fmu

    path = folder / f"{name}.fmu"
    single = len(blocks) == 1 and blocks[0] == name
    planned = interface(diagram, blocks, model_name=None if single else name.replace(".", "_"))
    write_fmu(planned, path, fmi_version)  # the export that was planned: traced once
    md = load_description(str(path), path.name)
    rows = planned.variables
    plan = ComponentPlan(name, blocks, path, description=md.description or "")
    by_name = {v.name: v for v in md.modelVariables}
    for row in rows:
        if row.name not in by_name:
            raise SSPExportError(
                f"component {name!r}: fmu.export.interface names a variable {row.name!r} that "
                f"its FMU does not have"
            )
        if row.causality in ("input", "output"):
            plan.endpoints[row.name] = (row.block, row.port, row.index)
    plan.units = _units(md)
    for variable in md.modelVariables:
        kind, ssp_type = variable.causality, _SSP_TYPES.get(variable.type)
        if kind not in ("input", "output", "parameter") or ssp_type is None:
            continue
        unit = variable.unit or (variable.declaredType.unit if variable.declaredType else None)
        known = unit if unit in plan.units else None  # a unit the FMU only names is left out
        plan.connectors.append(Connector(variable.name, kind, ssp_type, known))
        if kind == "parameter" and variable.start is not None:
            value = _value(ssp_type, variable.start)
            plan.parameters.append(Parameter(variable.name, ssp_type, value))
    return plan


def _value(ssp_type: str, start: object) -> Value:
    """A start value of the model description as the Python value of its SSP type."""
    text = str(start).strip()
    if ssp_type == "Real":
        return float(text)
    if ssp_type == "Integer":
        return int(text)
    if ssp_type == "Boolean":
        return text in ("true", "1", "True")
    return str(start)


def _units(md: ModelDescription) -> dict[str, Unit]:
    """The units the FMU defines, with their SI exponents (a unit it only names is left out)."""
    units = {}
    for unit in md.unitDefinitions:
        base = getattr(unit, "baseUnit", None)
        if base is None:
            continue
        units[unit.name] = Unit(
            unit.name,
            tuple(int(getattr(base, k, 0) or 0) for k in BASE_UNITS),
            float(getattr(base, "factor", 1.0) or 1.0),
            float(getattr(base, "offset", 0.0) or 0.0),
        )
    return units


def recorded_signals(diagram: Diagram) -> list[str]:
    """The ``block.port`` signals the diagram's recorders log, in order, each once."""
    signals: dict[str, None] = {}
    for recorder in diagram.recorders().values():
        signals.update(dict.fromkeys(recorder.signals))
    return list(signals)
