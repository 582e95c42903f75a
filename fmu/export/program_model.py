"""A part of a diagram as a :class:`~fmu.export.native.NativeModel`: generated C and its tables.

The part's program model (its variables, where each goes, the C of its tick
programs) is the one every generator uses, :mod:`blocks.codegen.plan`; here it
becomes the tables of the FMU's model core, the generic
``fmu/native/diagram_model.c``, which reads them from ``model_config.h``: the
start values of states, held values and constants, the program of each tick,
and what each value reference is (an input writing held values, an output
reading one, a parameter writing constants or initial states). Nothing here
knows a block type.
"""

from __future__ import annotations

from blocks.codegen.errors import CodegenError
from blocks.codegen.group import Group
from blocks.codegen.plan import KINDS, PartPlan
from blocks.engine.trace.c_source import c_literal, c_string
from blocks.engine.trace.diagram_trace import DiagramTrace
from fmu.errors import FMUExportError
from fmu.export.native import NATIVE_DIR, NativeModel
from fmu.export.variables import ExportVariable

#: The array codes of the model core's target table (diagram_model.c's IN_VALUES, ...).
_ARRAY = {"V": 0, "C": 1, "X": 2}
#: Its variable kinds (VARIABLE_INPUT, ...), in the order of :data:`blocks.codegen.plan.KINDS`.
_KIND = {kind: code for code, kind in enumerate(KINDS)}


def program_model(plan: PartPlan) -> NativeModel:
    """The :class:`NativeModel` of a part's plan: generated C, tables and variables."""
    group, trace = plan.group, plan.trace
    try:
        program = plan.program()
    except CodegenError as exc:
        raise FMUExportError(exc.message, block=exc.block) from exc
    rows, targets, export = [], [], []
    for vr, planned in enumerate(plan.planned):
        v = planned.variable
        first = len(targets)
        targets += [(_ARRAY[a], i) for a, i in planned.targets]
        rows.append((_KIND[planned.kind], first, len(targets) - first, planned.start))
        export.append(
            ExportVariable(
                v.name,
                vr,
                v.causality,
                start=v.start,
                unit=v.unit,
                description=v.description,
                tunable=planned.kind == "tunable",
            )
        )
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
        "MODEL_STATE_START": _table(c_literal(v) for v in plan.state_start()),
        "MODEL_VALUE_START": _table(c_literal(v) for v in plan.value_start()),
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
        dependencies=_dependencies(plan, trace),
    )


def _table(items) -> str:
    body = ", ".join(items)
    return "{" + (body or "0") + "}"


def _description(group: Group) -> str:
    kinds = ", ".join(f"{n} ({group.sub.blocks[n].type_name or 'block'})" for n in group.names)
    return f"blocks {'block' if group.single else 'sub-diagram'} {kinds}, base step " + (
        f"{group.base_step!r} s"
    )


def _dependencies(plan: PartPlan, trace: DiagramTrace) -> dict[int, list[int]]:
    """Output vr -> the input vrs its value depends on within a tick (direct feedthrough)."""
    input_of: dict[int, int] = {}
    output_at: dict[int, int] = {}
    for vr, v in enumerate(plan.variables):
        if v.causality == "input":
            input_of[plan.flat_index(v)] = vr
        elif v.causality == "output":
            output_at[plan.flat_index(v)] = vr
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
