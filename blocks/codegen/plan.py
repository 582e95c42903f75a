"""The program model of a part of a diagram: its variables, where each goes, and its C.

One code path for every generator of a part (an FMU, standalone C): a
:class:`~blocks.codegen.group.Group` is traced, its parameters are bound
(:mod:`blocks.codegen.parameters`), and each variable of its interface becomes a
:class:`PlannedVariable` saying what it is (an input, an output, a tunable or a
fixed parameter) and which entries of the program's flat vectors it reads or
writes: held values ``V`` (an input writes its Inport's, an output reads its
port's), constants ``C`` or initial states ``X`` (a parameter writes them). The
C of the tick programs comes from the one IR
(:func:`blocks.engine.trace.c_source.c_program`). Nothing here knows a block type
or an FMU.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from blocks.codegen.errors import CodegenError
from blocks.codegen.group import Group, InterfaceVariable
from blocks.codegen.parameters import CONSTANT, Binding, BoundParameter, bind_parameters
from blocks.engine.diagram import Endpoint
from blocks.engine.trace.c_source import CProgram, CSourceError, c_program
from blocks.engine.trace.diagram_trace import DiagramTrace, Layout
from blocks.errors import BlocksError
from blocks.library.registry import describe

#: What a variable is: an input, an output, a parameter that may change between ticks
#: (a tunable one: it only writes constants and its block says so), or one fixed at the start.
KINDS = ("input", "output", "fixed", "tunable")
#: The flat vectors a variable's targets are in: held values, constants, states.
VALUES, CONSTANTS, STATES = "V", CONSTANT, "X"


@dataclass(frozen=True)
class PlannedVariable:
    """One scalar variable of the part and the flat entries it writes (or, an output, reads).

    ``targets`` are (``"V"``, ``"C"`` or ``"X"``, flat index); ``start`` its value at
    the start (the diagram's value of a parameter, 0 for an input).
    """

    variable: InterfaceVariable
    kind: str
    targets: tuple[tuple[str, int], ...]
    start: float


@dataclass
class PartPlan:
    """Everything a generator of a part decides before writing C: variables and program."""

    group: Group
    binding: Binding
    variables: list[InterfaceVariable]
    planned: list[PlannedVariable] = field(default_factory=list)

    @property
    def parameters(self) -> list[BoundParameter]:
        """The bound parameters, in the order of their variables (after the ports')."""
        return self.binding.bound

    @property
    def trace(self) -> DiagramTrace:
        """The traced programs of the part's sub-diagram."""
        return self.binding.trace

    @property
    def layout(self) -> Layout:
        """Where each block's values and state are in the flat vectors."""
        return Layout.of(self.trace.plan)

    def program(self, entry: str = "blocks_program_tick") -> CProgram:
        """The C of the part's tick programs, dispatched by function ``entry``; a block
        C cannot run is refused, named."""
        try:
            return c_program(self.trace, list(self.group.sub.blocks), entry)
        except CSourceError as exc:
            raise CodegenError(f"{exc}", block=_first_block(str(exc), self.group)) from exc

    def state_start(self) -> list[float]:
        """The initial flat states, block by block."""
        return [float(x) for b in self.group.sub.blocks.values() for x in b.initial_state()]

    def value_start(self) -> list[float]:
        """The initial flat held values, port by port."""
        blocks = self.group.sub.blocks.values()
        return [float(x) for b in blocks for p in b.initial_output() for x in p]

    def flat_index(self, v: InterfaceVariable) -> int:
        """The flat held-value index an input variable writes (its Inport's) or an output reads."""
        return flat_index(self.group, self.layout, v)


def plan_part(group: Group) -> PartPlan:
    """Trace the group, bind its parameters and plan its variables (no C written)."""
    try:
        binding = bind_parameters(group)
    except BlocksError as exc:
        raise CodegenError(f"the blocks {', '.join(group.names)} do not trace: {exc}") from exc
    docs = _parameter_docs(group)
    variables = group.port_variables()
    for p in binding.bound:
        unit, text = docs.get((p.block, p.name), ("", ""))
        variables.append(
            InterfaceVariable(
                group.variable_name(p.block, p.item),
                "parameter",
                p.block,
                p.name,
                p.index,
                unit=unit,
                description=text,
                start=p.value,
            )
        )
    plan = PartPlan(group, binding, variables)
    layout = plan.layout
    tunable = _tunable(group)
    n_ports = len(variables) - len(binding.bound)
    for i, v in enumerate(variables):
        if v.causality in ("input", "output"):
            targets: tuple[tuple[str, int], ...] = ((VALUES, flat_index(group, layout, v)),)
            plan.planned.append(PlannedVariable(v, v.causality, targets, 0.0))
            continue
        bound = binding.bound[i - n_ports]
        only_constants = all(a == CONSTANT for a, _ in bound.targets)
        kind = "tunable" if only_constants and bound.name in tunable[bound.block] else "fixed"
        plan.planned.append(PlannedVariable(v, kind, tuple(bound.targets), bound.value))
    return plan


def _first_block(text: str, group: Group) -> str | None:
    return next((n for n in group.names if repr(n) in text), None)


def flat_index(group: Group, layout: Layout, v: InterfaceVariable) -> int:
    """The flat held-value index an input variable writes (its Inport's) or an output reads."""
    if v.causality == "input":
        block, port = _driver_of(group, v)
    else:
        end = group.flat_output(Endpoint(v.block, v.port))  # a subsystem's output: inside
        block, port = end.block, end.port
    ports = [p.name for p in group.sub.blocks[block].output_ports]
    return layout.output_components(block)[ports.index(port)][v.index - 1]


def _driver_of(group: Group, v: InterfaceVariable) -> tuple[str, str]:
    for inport, end in group.inports.items():
        if (end.block, end.port) == (v.block, v.port):
            return (inport, "y")
    raise CodegenError(f"no inport for {v.block}.{v.port}", block=v.block)


def _tunable(group: Group) -> dict[str, frozenset[str]]:
    return {n: frozenset(getattr(b, "tunable_parameters", ())) for n, b in group.sub.blocks.items()}


def _parameter_docs(group: Group) -> dict[tuple[str, str], tuple[str, str]]:
    """(block, parameter) -> (unit, first sentence of its doc), from the block library's docs."""
    found: dict[tuple[str, str], tuple[str, str]] = {}
    for name in group.names:
        block = group.sub.blocks[name]
        try:
            info = describe(block.type_name)
        except BlocksError:
            continue
        for p in info.parameters:
            found[(name, p.name)] = (unit_of_doc(p.doc), first_sentence(p.doc))
    return found


def unit_of_doc(doc: str) -> str:
    """The unit a parameter's doc gives after its first comma (``"Sample period, s; ..."``)."""
    head = doc.split(":")[0].split(";")[0].split(" (")[0].split(". ")[0].rstrip(".")
    if ", " not in head:
        return ""
    unit = head.split(", ")[1].strip()
    allowed = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789·./²³^-")
    if not unit or len(unit) > 16 or not set(unit) <= allowed or unit.isdigit():
        return ""
    return unit


def first_sentence(text: str) -> str:
    """The first sentence of a doc text, without its full stop."""
    return text.split(". ")[0].rstrip(".") if text else ""
