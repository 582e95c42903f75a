"""Standalone C99 for a part of a diagram: :func:`generate_part` and :func:`write_part`.

The part (a block, a group of blocks, a diagram without some of its blocks) is
chosen, traced and planned exactly as for an FMU export
(:func:`blocks.codegen.group.group_of`, :func:`blocks.codegen.plan.plan_part`);
its tick programs are the C of :func:`blocks.engine.trace.c_source.c_program`.
What cannot be generated is refused naming the block: a block that does not
trace (a Python function, an FMU), a continuous block, a recorder.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from blocks.codegen.errors import CodegenError
from blocks.codegen.group import group_of
from blocks.codegen.members import PartMembers, part_members
from blocks.codegen.names import STANDARD_TYPES, c_identifier
from blocks.codegen.operations import StepOperations, step_operations
from blocks.codegen.plan import PartPlan, plan_part
from blocks.codegen.sources import PRECISIONS, part_sources
from blocks.engine.diagram import Diagram
from blocks.engine.results_writing import write_atomic
from blocks.engine.trace.c_source import CProgram

#: The longest model name (it prefixes every identifier of the generated C).
MAX_NAME = 48


@dataclass
class GeneratedPart:
    """The C of a part, in memory: its files (name -> text) and what it was made from.

    ``operations`` counts what a step runs; ``constant_bytes`` the bytes of the
    ``static const`` number tables (states, values, constants at the start).
    """

    name: str
    precision: str
    files: dict[str, str]
    plan: PartPlan
    members: PartMembers
    program: CProgram
    operations: StepOperations

    @property
    def base_step(self) -> float:
        """The time one step advances, s."""
        return self.plan.group.base_step

    @property
    def constant_bytes(self) -> int:
        """Bytes of the start tables of states, held values and constants."""
        size = 8 if self.precision == "double" else 4
        p = self.program
        tables = max(p.state_count, 1) + max(p.value_count, 1) + max(len(p.constants), 1)
        return size * tables

    @property
    def input_columns(self) -> list[str]:
        """The input components, as the columns of the example main's CSV (after ``t``)."""
        return [c for m in self.members.inputs for c, _ in m.components]

    @property
    def output_columns(self) -> list[str]:
        """The output components, as the columns of the example main's CSV (after ``t``)."""
        return [c for m in self.members.outputs for c, _ in m.components]


def check_name(name: str) -> None:
    """Refuse a model name that is not a plain C identifier (it prefixes every name)."""
    if not isinstance(name, str) or c_identifier(name) != name or len(name) > MAX_NAME:
        raise CodegenError(
            f"the name {name!r} is not a C identifier of at most {MAX_NAME} characters "
            "(ASCII letters, digits and _, starting with a letter; not a C keyword)"
        )
    if f"{name}_t" in STANDARD_TYPES:
        raise CodegenError(f"the name {name!r} would make {name}_t, a type of C or POSIX")


def generate_part(
    diagram: Diagram,
    block_names: Sequence[str],
    *,
    name: str | None = None,
    base_step: float | None = None,
    precision: str = "double",
) -> GeneratedPart:
    """The C of blocks ``block_names`` of ``diagram`` (see the module doc).

    ``name`` prefixes every identifier (default: the block's name, or the
    diagram's with ``_part``, made a C identifier); ``base_step`` (s) is the tick
    of one step (default: the diagram's); ``precision`` is ``double`` or
    ``float``.
    """
    if precision not in PRECISIONS:
        raise CodegenError(f"precision must be one of {', '.join(PRECISIONS)}, not {precision!r}")
    if name is not None:
        check_name(name)
    group = group_of(diagram, block_names, base_step)
    model = name or c_identifier(group.sub.name, "part")[:MAX_NAME]
    if f"{model}_t" in STANDARD_TYPES:
        model += "_part"  # pid_t is POSIX's
    plan = plan_part(group)
    program = plan.program(f"{model}_program_")
    members = part_members(plan)
    text = part_sources(
        model,
        _description(diagram, plan),
        group.base_step,
        program,
        members,
        plan.value_start(),
        precision,
    )
    return GeneratedPart(
        model, precision, text.files, plan, members, program, step_operations(plan.trace)
    )


def write_part(part: GeneratedPart, folder: str | os.PathLike) -> list[Path]:
    """Write the files of ``part`` into ``folder`` (made if missing), each atomically."""
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    return [write_atomic(root / n, text.encode()) for n, text in part.files.items()]


def generate_c(
    diagram: Diagram,
    block_names: Sequence[str],
    folder: str | os.PathLike,
    *,
    name: str | None = None,
    base_step: float | None = None,
    precision: str = "double",
) -> GeneratedPart:
    """Generate the C of ``block_names`` of ``diagram`` into ``folder``; returns what it wrote."""
    part = generate_part(diagram, block_names, name=name, base_step=base_step, precision=precision)
    write_part(part, folder)
    return part


def _description(diagram: Diagram, plan: PartPlan) -> str:
    group = plan.group
    kinds = ", ".join(f"{n} ({group.sub.blocks[n].type_name or 'block'})" for n in group.names)
    what = "block" if group.single else "blocks"
    return f"Diagram {diagram.name}, {what} {kinds}"
