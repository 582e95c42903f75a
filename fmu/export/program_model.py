"""A group of blocks as a :class:`~fmu.export.native.NativeModel`: generated C and its tables.

The C of the group's tick programs comes from the one IR
(:func:`blocks.engine.trace.c_source.c_program`); the FMU's model core is the
generic ``fmu/native/diagram_model.c``, which reads the tables written here
into ``model_config.h``: the start values of states, held values and
constants, the program of each tick, and what each value reference is (an
input writing held values, an output reading one, a parameter writing
constants or initial states). Nothing here knows a block type.
"""

from __future__ import annotations

from dataclasses import dataclass

from blocks.engine.trace.c_source import CSourceError, c_literal, c_program, c_string
from blocks.engine.trace.diagram_trace import DiagramTrace, Layout
from blocks.errors import BlocksError
from blocks.library.registry import describe
from fmu.errors import FMUExportError
from fmu.export.group import Group, InterfaceVariable
from fmu.export.native import NATIVE_DIR, NativeModel
from fmu.export.parameters import CONSTANT, Binding, BoundParameter, bind_parameters
from fmu.export.variables import ExportVariable

_ARRAY = {"V": 0, CONSTANT: 1, "X": 2}
_KIND = {"input": 0, "output": 1, "fixed": 2, "tunable": 3}


@dataclass
class ExportPlan:
    """Everything an export of a group decides before compiling: variables and program."""

    group: Group
    binding: Binding
    variables: list[InterfaceVariable]

    @property
    def parameters(self) -> list[BoundParameter]:
        """The bound parameters, in the order of their variables (after the ports')."""
        return self.binding.bound


def plan_export(group: Group) -> ExportPlan:
    """Trace the group, bind its parameters and list its variables (no C compiled)."""
    try:
        binding = bind_parameters(group)
    except BlocksError as exc:
        raise FMUExportError(f"the blocks {', '.join(group.names)} do not trace: {exc}") from exc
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
    return ExportPlan(group, binding, variables)


def program_model(plan: ExportPlan) -> NativeModel:
    """The :class:`NativeModel` of an export plan: generated C, tables and variables."""
    group, trace = plan.group, plan.binding.trace
    names = list(group.sub.blocks)
    try:
        program = c_program(trace, names)
    except CSourceError as exc:
        raise FMUExportError(f"{exc}", block=_first_block(str(exc), group)) from exc
    layout = Layout.of(trace.plan)
    rows, targets, export = [], [], []
    tunable = _tunable(group)
    n_ports = len(plan.variables) - len(plan.parameters)
    for vr, v in enumerate(plan.variables):
        first = len(targets)
        if v.causality in ("input", "output"):
            targets.append((0, _flat_index(group, layout, v)))
            kind = v.causality
            start = 0.0
        else:
            bound = plan.parameters[vr - n_ports]
            targets += [(_ARRAY[a], i) for a, i in bound.targets]
            only_constants = all(a == CONSTANT for a, _ in bound.targets)
            kind = "tunable" if only_constants and bound.name in tunable[bound.block] else "fixed"
            start = bound.value
        rows.append((_KIND[kind], first, len(targets) - first, start))
        export.append(
            ExportVariable(
                v.name,
                vr,
                v.causality,
                start=v.start,
                unit=v.unit,
                description=v.description,
                tunable=kind == "tunable",
            )
        )
    states = _state_start(group)
    values = _value_start(group)
    config = {
        "MODEL_BASE_STEP": c_literal(group.base_step),
        "MODEL_STATES": str(program.state_count),
        "MODEL_VALUES": str(program.value_count),
        "MODEL_CONSTANTS": str(len(program.constants)),
        "MODEL_SCRATCH": str(program.scratch),
        "MODEL_STARTUP": str(len(program.startup)),
        "MODEL_PHASES": str(len(program.phases)),
        "MODEL_VARIABLES": str(len(rows)),
        "MODEL_TARGETS": str(len(targets)),
        "MODEL_FAULTS": str(len(program.faults)),
        "MODEL_STATE_START": _table(c_literal(v) for v in states),
        "MODEL_VALUE_START": _table(c_literal(v) for v in values),
        "MODEL_CONSTANT_START": _table(c_literal(v) for v in program.constants),
        "MODEL_STARTUP_PROGRAMS": _table(str(p) for p in program.startup),
        "MODEL_PHASE_PROGRAMS": _table(str(p) for p in program.phases),
        "MODEL_VARIABLE_TABLE": _table(f"{{{k}, {f}, {n}, {c_literal(s)}}}" for k, f, n, s in rows),
        "MODEL_TARGET_TABLE": _table(f"{{{a}, {i}}}" for a, i in targets),
        "MODEL_FAULT_TEXTS": _table(c_string(t) for t in program.faults),
    }
    return NativeModel(
        model_name=group.sub.name,
        description=_description(group),
        step_size=group.base_step,
        variables=export,
        sources=[NATIVE_DIR / "diagram_model.c"],
        headers=[NATIVE_DIR / "blocks_model.h"],
        config=config,
        generated={"model_program.c": program.source},
        dependencies=_dependencies(plan, trace, layout),
    )


def _table(items) -> str:
    body = ", ".join(items)
    return "{" + (body or "0") + "}"


def _first_block(text: str, group: Group) -> str | None:
    return next((n for n in group.names if repr(n) in text), None)


def _flat_index(group: Group, layout: Layout, v: InterfaceVariable) -> int:
    """The flat held-value index an input variable writes (its Inport's) or an output reads."""
    block, port = _driver_of(group, v) if v.causality == "input" else (v.block, v.port)
    ports = [p.name for p in group.sub.blocks[block].output_ports]
    return layout.output_components(block)[ports.index(port)][v.index - 1]


def _driver_of(group: Group, v: InterfaceVariable) -> tuple[str, str]:
    for inport, end in group.inports.items():
        if (end.block, end.port) == (v.block, v.port):
            return (inport, "y")
    raise FMUExportError(f"no inport for {v.block}.{v.port}")


def _state_start(group: Group) -> list[float]:
    return [float(x) for b in group.sub.blocks.values() for x in b.initial_state()]


def _value_start(group: Group) -> list[float]:
    return [float(x) for b in group.sub.blocks.values() for p in b.initial_output() for x in p]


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


def _description(group: Group) -> str:
    kinds = ", ".join(f"{n} ({group.sub.blocks[n].type_name or 'block'})" for n in group.names)
    return f"blocks {'block' if group.single else 'sub-diagram'} {kinds}, base step " + (
        f"{group.base_step!r} s"
    )


def _dependencies(plan: ExportPlan, trace: DiagramTrace, layout: Layout) -> dict[int, list[int]]:
    """Output vr -> the input vrs its value depends on within a tick (direct feedthrough)."""
    input_of: dict[int, int] = {}
    output_at: dict[int, int] = {}
    for vr, v in enumerate(plan.variables):
        if v.causality == "input":
            input_of[_flat_index(plan.group, layout, v)] = vr
        elif v.causality == "output":
            output_at[_flat_index(plan.group, layout, v)] = vr
    found: dict[int, set[int]] = {vr: set() for vr in output_at.values()}
    for tick in trace.programs:
        nodes = tick.program.nodes
        reads: list[frozenset[int]] = []
        for node in nodes:
            here: set[int] = set()
            if node.op == "held" and node.attr in input_of:
                here.add(input_of[node.attr])
            for a in node.args:
                here |= reads[a]
            reads.append(frozenset(here))
        for j, n in tick.writes:
            if j in output_at:
                found[output_at[j]] |= reads[n]
    return {vr: sorted(deps) for vr, deps in found.items()}
