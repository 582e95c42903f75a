"""The members of the generated structs: inputs, outputs, tunable parameters and states.

Each :class:`Member` is one port, parameter or block state of the part, named
after the diagram (``controller_Fa`` in a group, ``Fa`` for a single block;
sanitized, unique in its struct) with its shape (``()`` a scalar, ``(n,)`` a
vector, ``(r, c)`` a matrix, row-major as the component numbers), its unit and
description, and per component the flat entries of the program it writes or
reads (:class:`~blocks.codegen.plan.PlannedVariable`). The variable names of
the part (``controller.q[1]``) name the components in CSV files.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from blocks.codegen.names import Namer
from blocks.codegen.plan import PartPlan, PlannedVariable
from blocks.engine.subsystem import find_block


@dataclass
class Member:
    """One member of a generated struct (see the module doc)."""

    name: str
    label: str  # ``block.port``, ``block.parameter`` or ``block`` (a state)
    shape: tuple[int, ...]
    unit: str = ""
    description: str = ""
    #: Per component (row-major): the variable name of the part and its flat targets.
    components: list[tuple[str, tuple[tuple[str, int], ...]]] = field(default_factory=list)
    start: list[float] = field(default_factory=list)

    @property
    def size(self) -> int:
        """The number of components."""
        n = 1
        for d in self.shape:
            n *= d
        return n

    def element(self, i: int) -> str:
        """The C expression of component ``i`` (0-based, row-major) after the member's name."""
        if not self.shape:
            return self.name
        if len(self.shape) == 1:
            return f"{self.name}[{i}]"
        row, col = divmod(i, self.shape[1])
        return f"{self.name}[{row}][{col}]"


@dataclass
class PartMembers:
    """The members of the inputs, outputs, parameters and states structs, in order.

    ``fixed`` lists the parameters the generated code keeps at the diagram's
    values, as (``block.parameter``, why).
    """

    inputs: list[Member]
    outputs: list[Member]
    parameters: list[Member]
    states: list[Member]
    fixed: list[tuple[str, str]]


def part_members(plan: PartPlan) -> PartMembers:
    """The struct members of a part's plan."""
    group = plan.group
    inputs = _port_members(plan, "input")
    outputs = _port_members(plan, "output")
    parameters: list[Member] = []
    namer = Namer()
    n_ports = len(plan.variables) - len(plan.parameters)
    by_name: dict[tuple[str, str], Member] = {}
    fixed: dict[str, str] = {}
    for planned, bound in zip(plan.planned[n_ports:], plan.parameters, strict=True):
        label = f"{bound.block}.{bound.name}"
        if planned.kind != "tunable":
            fixed[label] = (
                "it sets an initial state (set m->states after init)"
                if any(a == "X" for a, _ in planned.targets)
                else "its block does not declare it tunable"
            )
            continue
        key = (bound.block, bound.name)
        if key not in by_name:
            stem = group.variable_name(bound.block, bound.name).replace(".", "_")
            by_name[key] = Member(
                namer.name(stem, "parameter"),
                label,
                bound.shape,
                planned.variable.unit,
                planned.variable.description,
            )
            parameters.append(by_name[key])
        member = by_name[key]
        member.components.append((planned.variable.name, planned.targets))
        member.start.append(planned.start)
    for (block, name), why in plan.binding.fixed.items():
        if not why.startswith(("not a number", "it sets the sample time")):
            fixed[f"{block}.{name}"] = why
    states: list[Member] = []
    namer = Namer()
    offsets = plan.trace.state_offset
    for index, (name, block) in enumerate(group.sub.blocks.items()):
        width = plan.trace.state_widths[index]
        if not width:
            continue
        member = Member(
            namer.name(name, "block"),
            name,
            (width,),
            description=f"state of block {name} ({block.type_name or type(block).__name__})",
        )
        member.components = [
            (f"{name}.state[{i + 1}]", (("X", offsets[index] + i),)) for i in range(width)
        ]
        member.start = [float(x) for x in block.initial_state()]
        states.append(member)
    return PartMembers(inputs, outputs, parameters, states, list(fixed.items()))


def _port_members(plan: PartPlan, causality: str) -> list[Member]:
    """One member per input (or output) port, its components in order."""
    group = plan.group
    namer = Namer()
    members: list[Member] = []
    by_port: dict[tuple[str, str], Member] = {}
    rows: list[PlannedVariable] = [p for p in plan.planned if p.kind == causality]
    for planned in rows:
        v = planned.variable
        key = (v.block, v.port)
        if key not in by_port:
            block = find_block(group.diagram, v.block)  # a subsystem's, for its interface
            port = block.input_port(v.port) if causality == "input" else block.output_port(v.port)
            stem = group.variable_name(v.block, v.port).replace(".", "_")
            by_port[key] = Member(
                namer.name(stem, causality),
                f"{v.block}.{v.port}",
                () if port.width == 1 else (port.width,),
                port.unit,
                port.description,
            )
            members.append(by_port[key])
        by_port[key].components.append((v.name, planned.targets))
        by_port[key].start.append(planned.start)
    return members
