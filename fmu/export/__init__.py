"""Exporting a block, or a group of blocks of a diagram, as a native FMU.

:func:`export_fmu` builds one block, :func:`export_group_fmu` a sub-diagram,
as a native FMI 2.0 or 3.0 co-simulation FMU: the blocks' traced programs are
generated as C (:mod:`blocks.engine.trace.c_source`) and compiled with the
system's C compiler around the generic model core and FMI glue
(:mod:`fmu.export.build`); it runs in any FMI host. :func:`interface` says what
the FMU's variables will be without compiling anything. Python blocks that do
not trace can go through :mod:`fmu.export.python_fmu` (pythonfmu), whose FMUs
need a Python host.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from blocks.codegen.errors import CodegenError
from blocks.codegen.group import Group, InterfaceVariable, group_of
from blocks.codegen.plan import PartPlan, plan_part
from blocks.engine.block import Block
from blocks.engine.diagram import Diagram
from fmu.errors import FMUExportError
from fmu.export.build import build_fmu
from fmu.export.program_model import program_model
from fmu.names import MAX_IDENTIFIER, identifier_problem, model_identifier, xml_text_problem

FMI_VERSIONS = ("2.0", "3.0")


class FmuInterface:
    """The variables an export of some blocks will have, and why other parameters are fixed.

    ``variables`` are :class:`~blocks.codegen.group.InterfaceVariable` rows in
    value-reference order; ``fixed`` maps (block, parameter) to the reason it
    is not an FMU parameter (it keeps its value from the diagram).
    """

    def __init__(self, plan: PartPlan) -> None:
        self.plan = plan
        self.model_name: str = plan.group.sub.name
        self.base_step: float = plan.group.base_step
        self.variables: list[InterfaceVariable] = plan.variables
        self.fixed: dict[tuple[str, str], str] = plan.binding.fixed


def interface(
    diagram: Diagram,
    block_names: Sequence[str],
    base_step: float | None = None,
    model_name: str | None = None,
) -> FmuInterface:
    """What exporting ``block_names`` of ``diagram`` gives, without compiling.

    One name: the variables are named after the block's ports and parameters
    (``q[1]``, ``ke``); several: after the endpoints (``arm.q[1]``, ``arm.ke``).
    """
    if model_name is not None:
        check_model_name(model_name)
    try:
        group: Group = group_of(diagram, block_names, base_step)
        if model_name:
            group.sub.name = model_name
        else:
            _check_default_name(group.sub.name, diagram.name, len(group.names))
        return FmuInterface(plan_part(group))
    except CodegenError as exc:  # the part of the diagram, said as of an FMU export
        raise FMUExportError(exc.message, block=exc.block, port=exc.port) from exc


def check_model_name(name: str) -> None:
    """Refuse a model name given for an export unless it is a model identifier.

    The name is the FMU's modelName and modelIdentifier (the binary's file
    name): ASCII letters, digits and ``_``, not starting with a digit, at most
    :data:`fmu.names.MAX_IDENTIFIER` characters.
    """
    problem = identifier_problem(name) if isinstance(name, str) else "is not text"
    if problem:
        raise FMUExportError(f"the model name {shown(name)} {problem}")


def _check_default_name(name: str, diagram_name: str, blocks: int) -> None:
    """Refuse a model name made from the diagram's (or the block's) that an FMU cannot carry."""
    source = "the diagram's name" if blocks > 1 else "the block's name"
    problem = xml_text_problem(name)
    if problem is None and len(model_identifier(name)) > MAX_IDENTIFIER:
        problem = f"makes a model identifier of more than {MAX_IDENTIFIER} characters"
    if problem:
        raise FMUExportError(
            f"the model name {shown(name)}, from {source}, {problem}; give the FMU a model "
            "name (--name, or model_name=)"
        )


def shown(text: str, limit: int = 40) -> str:
    """``text`` for a message: its repr, cut after ``limit`` characters."""
    if not isinstance(text, str) or len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}..."


def export_fmu(
    diagram_or_block: Diagram | Block,
    block_name: str,
    path: str | os.PathLike,
    fmi_version: str = "2.0",
    base_step: float | None = None,
) -> Path:
    """Write block ``block_name`` of ``diagram_or_block`` as a native co-simulation FMU at ``path``.

    With a :class:`Block`, ``block_name`` is the model's name. The FMU's
    inputs, outputs and parameters carry the block's port and parameter names,
    units and descriptions; its communication step is a whole multiple of the
    base step (s): by default the diagram's, or the block's sample period.
    """
    if isinstance(diagram_or_block, Block):
        diagram = Diagram(block_name)
        diagram.add(block_name, diagram_or_block)
    else:
        diagram = diagram_or_block
    return export_group_fmu(diagram, [block_name], path, fmi_version, base_step=base_step)


def export_group_fmu(
    diagram: Diagram,
    block_names: Sequence[str],
    path: str | os.PathLike,
    fmi_version: str = "2.0",
    model_name: str | None = None,
    base_step: float | None = None,
) -> Path:
    """Write the blocks ``block_names`` of ``diagram`` as one native co-simulation FMU.

    The connections among them are inside; every input driven from outside the
    group is an FMU input (``block.port[i]``), every output that feeds a block
    outside the group (or is recorded, or feeds nothing) an FMU output; their
    multi-rate schedule runs inside, one tick per base step. Parameters the
    FMU can set are FMU parameters (``block.param``), with the diagram's
    values as start values.
    """
    return write_fmu(interface(diagram, block_names, base_step, model_name), path, fmi_version)


def write_fmu(found: FmuInterface, path: str | os.PathLike, fmi_version: str = "2.0") -> Path:
    """Compile the export that :func:`interface` planned into the FMU file ``path``."""
    if fmi_version not in FMI_VERSIONS:
        raise FMUExportError(f"fmi_version must be one of {', '.join(FMI_VERSIONS)}")
    return build_fmu(program_model(found.plan), path, fmi_version)


__all__ = [
    "FMI_VERSIONS",
    "FmuInterface",
    "InterfaceVariable",
    "check_model_name",
    "export_fmu",
    "export_group_fmu",
    "interface",
    "write_fmu",
]
