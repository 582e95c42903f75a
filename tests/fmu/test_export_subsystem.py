"""A subsystem exported as one FMU (issue 22, item 7): ``blocks fmu export DIAGRAM controller``.

The subsystem's blocks are the FMU, its declared interface the FMU's ports, under the
interface's names: one input ``x_dot[1..2]`` where the flat diagram has two inner inputs
(``xi_dot.u1`` and ``adaptive.x_dot``), one output ``Fa[1..2]``. Run in the loop in place
of the subsystem, the FMU gives figure1_subsystems.yaml's run bit for bit, through the
contact with the wall.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram, load_text
from blocks.engine import Diagram, Simulator
from fmu.block import FMUBlock
from fmu.description import load_description
from fmu.errors import FMUExportError
from fmu.export import export_group_fmu, interface

from .native_tools import require_c_compiler

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"
FIGURE1_SUBSYSTEMS = DIAGRAMS / "figure1_subsystems.yaml"
#: Long enough to reach the wall (about 5.05 s) and push on it: the force input matters.
DURATION = 6.0
RECORDED = ["trajectory.xd", "arm.x", "arm.x_dot", "arm.q", "arm.qd", "arm.F", "controller.Fa"]


@pytest.fixture(scope="module")
def controller_fmu(tmp_path_factory):
    require_c_compiler()
    path = tmp_path_factory.mktemp("subsystem") / "controller.fmu"
    assert main(["fmu", "export", str(FIGURE1_SUBSYSTEMS), "controller", "-o", str(path)]) == 0
    return path


def test_the_fmus_ports_are_the_subsystems_interface(controller_fmu):
    md = load_description(str(controller_fmu), controller_fmu.name)
    assert md.modelName == "controller" and md.coSimulation.modelIdentifier == "controller"
    by_causality: dict[str, list[str]] = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v.name)
    ports = ("xd", "xd_dot", "xd_ddot", "x", "x_dot", "q", "qd", "F")
    assert by_causality["input"] == [f"{p}[{i}]" for p in ports for i in (1, 2)]
    assert by_causality["output"] == ["Fa[1]", "Fa[2]"]
    assert "adaptive.Gamma" in by_causality["parameter"]  # named inside the subsystem
    units = {
        v.name: v.unit or (v.declaredType.unit if v.declaredType else None)
        for v in md.modelVariables
    }
    assert units["xd[1]"] == "m" and units["x_dot[2]"] == "m/s" and units["Fa[1]"] == "N"
    # Fa depends within the step on every input: each reaches the law through sums alone
    # (xd through x0 = xd + xa and xi = x - x0, F through its own input of the law), and an
    # input that drives two inner inputs (x_dot) is one dependency
    for output in md.outputs:
        assert [d.name for d in output.dependencies] == by_causality["input"]


def test_in_the_loop_it_equals_the_native_run(controller_fmu):
    loaded = load_diagram(FIGURE1_SUBSYSTEMS)
    flat = loaded.diagram
    loop = Diagram("figure1_controller_fmu")
    loop.add("trajectory", flat.blocks["trajectory"])
    loop.add("controller", FMUBlock(str(controller_fmu), dt=0.001))
    loop.add("arm", flat.blocks["arm"])
    for port in ("xd", "xd_dot", "xd_ddot"):
        loop.connect(f"trajectory.{port}", f"controller.{port}")
    for port in ("x", "x_dot", "q", "qd", "F"):
        loop.connect(f"arm.{port}", f"controller.{port}")
    loop.connect("controller.Fa", "arm.Fa")
    loop.record(*RECORDED)
    ours = Simulator(loop, base_step=loaded.base_step).run(DURATION)
    theirs = Simulator(flat, base_step=loaded.base_step).run(DURATION)
    assert theirs["arm.F"][:, 0].min() < -1.0  # the arm reached the wall
    for signal in RECORDED:
        assert np.array_equal(ours[signal], theirs[signal]), signal


NESTED_TWICE = """\
base_step: 0.1
duration: 1
blocks:
  r: {type: constant, value: [1.0, 2.0]}
  outer:
    type: subsystem
    inputs: {u: [inner.u, g.u]}
    outputs: {y: s.y}
    blocks:
      g: {type: gain, K: 3.0, width: 2}
      s: {type: sum, signs: "++", width: 2}
      inner:
        type: subsystem
        inputs: {u: k.u}
        outputs: {y: k.y}
        blocks:
          k: {type: gain, K: 2.0, width: 2}
    connections:
      - inner.y -> s.u1
      - g.y -> s.u2
connections: [r.y -> outer.u]
record: [outer.y]
"""


def test_a_nested_subsystem_and_a_subsystem_among_blocks(tmp_path):
    diagram = load_text(NESTED_TWICE, "twice.yaml").diagram
    # a subsystem inside another, by its scoped name: its interface
    found = interface(diagram, ["outer.inner"], 0.1)
    assert [v.name for v in found.variables if v.causality != "parameter"] == [
        "u[1]",
        "u[2]",
        "y[1]",
        "y[2]",
    ]
    assert [v.name for v in found.variables if v.causality == "parameter"] == ["k.K"]
    # the outer one: its input drives two inner inputs, one FMU input per component
    outer = interface(diagram, ["outer"], 0.1)
    assert [v.name for v in outer.variables if v.causality == "input"] == ["u[1]", "u[2]"]
    assert sorted(v.name for v in outer.variables if v.causality == "parameter") == [
        "g.K",
        "inner.k.K",
    ]
    # among several names, a subsystem stands for its blocks (named as blocks of a group)
    mixed = interface(diagram, ["r", "outer"], 0.1)
    assert "outer.s.y[1]" in [v.name for v in mixed.variables]
    with pytest.raises(FMUExportError, match="no block 'outer.nothing'.*its subsystems outer"):
        interface(diagram, ["outer.nothing"], 0.1)
    require_c_compiler()
    path = export_group_fmu(diagram, ["outer"], tmp_path / "outer.fmu", base_step=0.1)
    loop = Diagram("loop")
    loop.add("r", diagram.blocks["r"])
    loop.add("outer", FMUBlock(str(path), dt=0.1))
    loop.connect("r.y", "outer.u")
    loop.record("outer.y")
    ours = Simulator(loop, base_step=0.1).run(1.0)["outer.y"]
    assert np.array_equal(ours[-1], [1.0 * (2 + 3), 2.0 * (2 + 3)])  # (2 + 3) u
    assert np.array_equal(ours, Simulator(diagram, base_step=0.1).run(1.0)["outer.y"])
