"""A subsystem as the part of generated C (issue 22, item 7, through the one part selection):
``blocks codegen DIAGRAM controller`` and ``blocks sil DIAGRAM controller``.

The part of a subsystem has its declared interface as its inputs and outputs (members
``xd``, ``x_dot``, ``Fa``). The check in the loop feeds each input what drives it in the
simulation: for a subsystem's input, what drives it outside; for an input of a block
inside a subsystem (``controller.impedance.F_error``), its driver by the scoped name (it
was read as zeros before: the label was split at its first dot).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from blocks.codegen.generate import generate_part
from blocks.codegen.sil import check_part, sil_case
from blocks.diagram_file import load_diagram
from blocks.engine import Simulator

from .c_tools import gcc

FIGURE1_SUBSYSTEMS = Path(__file__).resolve().parents[2] / "diagrams" / "figure1_subsystems.yaml"
#: Through the contact with the wall (about 5.05 s): the force input is not zero.
DURATION = 6.0


def loaded():
    return load_diagram(FIGURE1_SUBSYSTEMS)


def test_the_parts_members_are_the_subsystems_interface():
    part = generate_part(loaded().diagram, ["controller"])
    inputs = [(m.name, m.label, m.shape, m.unit) for m in part.members.inputs]
    assert inputs[0] == ("xd", "controller.xd", (2,), "m")
    assert [m.name for m in part.members.inputs] == [
        "xd",
        "xd_dot",
        "xd_ddot",
        "x",
        "x_dot",
        "q",
        "qd",
        "F",
    ]
    assert [(m.name, m.label) for m in part.members.outputs] == [("Fa", "controller.Fa")]
    # a parameter is named inside the subsystem (desired_force, not controller_desired_force)
    assert [m.name for m in part.members.parameters] == ["desired_force_value"]


def test_the_check_feeds_a_subsystems_inputs_what_drives_them_outside(tmp_path):
    diagram = loaded().diagram
    case = sil_case(diagram, ["controller"], duration=DURATION)
    run = Simulator(diagram).run(DURATION)
    # the inputs, two columns each, in the interface's order: xd, xd_dot, xd_ddot, x,
    # x_dot, q, qd, F; all but xd_ddot are recorded by the diagram
    fed = {"trajectory.xd": 0, "trajectory.xd_dot": 2, "arm.x": 6, "arm.x_dot": 8, "arm.q": 10}
    fed |= {"arm.qd": 12, "arm.F": 14}
    for signal, column in fed.items():
        assert np.array_equal(case.inputs[:, column : column + 2], run[signal]), signal
    assert case.inputs[:, 14].min() < -1.0  # the arm pushes on the wall
    assert np.array_equal(case.expected, run["controller.Fa"])
    report = check_part(diagram, ["controller"], duration=DURATION, folder=tmp_path, compiler=gcc())
    assert report.steps_run == report.steps_simulated == 6001
    assert report.bit_equal, "\n".join(report.lines())


def test_a_block_inside_a_subsystem_reads_its_input_by_its_scoped_name():
    diagram = loaded().diagram
    case = sil_case(diagram, ["controller.impedance"], duration=DURATION)
    diagram.record("controller.force_error.y", recorder="check")
    run = Simulator(diagram).run(DURATION)
    assert np.array_equal(case.inputs, run["controller.force_error.y"])
    assert np.abs(case.inputs).max() > 1.0
