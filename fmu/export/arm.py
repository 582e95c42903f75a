"""The two-link arm as a native FMU: its variables, and the generated C kernel it wraps.

The model core ``fmu/native/arm_component.c`` holds the FMU's variables by
value reference (the table below) and calls the generated
``blocks/library/arm/c/arm_model.c`` (``arm_advance``: RK4 with the block's
substeps per communication step, the wall acting continuously), so the FMU
and the ``two_link_arm`` block integrate alike.
"""

from __future__ import annotations

from pathlib import Path

from blocks.engine.block import Block
from blocks.engine.members import Members
from blocks.library.registry import describe
from fmu.errors import FMUExportError
from fmu.export.native import NATIVE_DIR, NativeModel
from fmu.export.variables import ExportVariable

#: Where the figure1 code generator writes the arm's C kernel.
ARM_C_DIR = Path(__file__).resolve().parents[2] / "blocks" / "library" / "arm" / "c"

#: (parameter, unit) in value-reference order from 12, as in arm_component.c.
REAL_PARAMETERS = (
    ("l1", "m"),
    ("l2", "m"),
    ("m1", "kg"),
    ("m2", "kg"),
    ("g", "m/s2"),
    ("x1e", "m"),
    ("ke", "N/m"),
    ("be", "N.s/m"),
)
INPUTS = (("Fa", 2),)
OUTPUTS = (("q", 2), ("qd", 2), ("x", 2), ("x_dot", 2), ("F", 2))


def arm_model(block: Block, name: str) -> NativeModel:
    """The arm ``block`` as a :class:`NativeModel` (variables named after its ports)."""
    _check_layout(block, name)
    docs = {p.name: p.doc for p in describe(block.type_name).parameters}
    values = block.parameters()
    for key, value in values.items():
        if isinstance(value, Members):
            raise FMUExportError(
                f"block {name!r}: parameter {key!r} has one value per member; an FMU carries "
                "one value per parameter",
                block=name,
            )
    variables: list[ExportVariable] = []
    vr = 0
    for port in (*block.input_ports, *block.output_ports):
        causality = "input" if port in block.input_ports else "output"
        for i in range(port.width):
            variables.append(
                ExportVariable(
                    f"{port.name}[{i + 1}]",
                    vr,
                    causality,
                    start=0.0 if causality == "input" else None,
                    unit=port.unit,
                    description=f"{port.description} ({i + 1})" if port.description else "",
                )
            )
            vr += 1
    reals: list[float] = [0.0] * vr
    for key, unit in REAL_PARAMETERS:
        value = float(values[key])
        variables.append(
            ExportVariable(
                key,
                vr,
                "parameter",
                start=value,
                unit=unit,
                description=_first_sentence(docs.get(key, "")),
            )
        )
        reals.append(value)
        vr += 1
    state = tuple(float(v) for v in block.initial_state())
    for base, unit, what, comps in (
        ("q0", "rad", "initial joint angle", state[:2]),
        ("qd0", "rad/s", "initial joint velocity", state[2:]),
    ):
        for i, value in enumerate(comps):
            variables.append(
                ExportVariable(
                    f"{base}[{i + 1}]",
                    vr,
                    "parameter",
                    start=value,
                    unit=unit,
                    description=f"{what} q{i + 1}",
                )
            )
            reals.append(value)
            vr += 1
    min_det = float(values["min_det"])
    variables.append(
        ExportVariable(
            "min_det",
            vr,
            "parameter",
            start=min_det,
            unit="m2",
            description=_first_sentence(docs.get("min_det", "")),
        )
    )
    reals.append(min_det)
    vr += 1
    substeps = int(values["substeps"])
    variables.append(
        ExportVariable(
            "substeps",
            vr,
            "parameter",
            kind="Integer",
            start=substeps,
            description="RK4 steps per communication step",
        )
    )
    wall = bool(values["wall"])
    variables.append(
        ExportVariable(
            "wall",
            vr + 1,
            "parameter",
            kind="Boolean",
            start=wall,
            description=_first_sentence(docs.get("wall", "")),
        )
    )
    config = {
        "MODEL_DEFAULT_REALS": "{" + ", ".join(repr(v) for v in reals) + "}",
        "MODEL_DEFAULT_SUBSTEPS": str(substeps),
        "MODEL_DEFAULT_WALL": "1" if wall else "0",
    }
    return NativeModel(
        model_name=name,
        description="Two-link arm touching a wall (blocks two_link_arm, Figure 1): inputs Fa, "
        "outputs q, qd, x, x_dot, F; RK4 with `substeps` steps per communication step",
        step_size=float(values["dt"]),
        variables=variables,
        sources=[NATIVE_DIR / "arm_component.c", ARM_C_DIR / "arm_model.c"],
        headers=[NATIVE_DIR / "blocks_model.h", ARM_C_DIR / "arm_model.h"],
        config=config,
    )


def _check_layout(block: Block, name: str) -> None:
    ports = (
        tuple((p.name, p.width) for p in block.input_ports),
        tuple((p.name, p.width) for p in block.output_ports),
    )
    if ports != (INPUTS, OUTPUTS) or block.has_direct_feedthrough:
        raise FMUExportError(
            f"block {name!r}: its ports {ports} are not the layout of fmu/native/arm_component.c "
            f"{(INPUTS, OUTPUTS)}; update the model core and fmu/export/arm.py together",
            block=name,
        )


def _first_sentence(text: str) -> str:
    return text.split(". ")[0].rstrip(".") if text else ""
