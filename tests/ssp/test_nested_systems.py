"""Subsystems as nested SSP systems (issue 22, item 7): exported, imported back, run.

A subsystem of the diagram is an ``ssd:System`` nested in the system of the level it is
written in: its interface ports are its own connectors, the wires through its border
connections to them. Imported, each nested system is a subsystem again, flattened, so that
the blocks and the recorded signals have the names they had (``controller.impedance.xa``,
``controller.Fa``), and the run equals the native one bit for bit: Figure 1 with its
controller a subsystem, and a loop through subsystems three deep with a group inside.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram, load_text
from blocks.engine import Simulator
from blocks.engine.subsystem import Subsystem
from fmu.block import FMUBlock
from fmu.ssp.components import ComponentPlan, partition
from fmu.ssp.errors import SSPExportError
from fmu.ssp.reader import read_package
from fmu.ssp.writer import _Levels, export_ssp
from tests.fmu.native_tools import require_c_compiler
from tests.yaml.test_drawing_layout import NESTED

from .conftest import ROOT
from .ssp_files import write_ssp

FIGURE1_SUBSYSTEMS = ROOT / "diagrams" / "figure1_subsystems.yaml"
DURATION = 2.0


@pytest.fixture(scope="module")
def figure1_package(tmp_path_factory):
    """figure1_subsystems.yaml over 2 s as a package, a component per block (12 FMUs)."""
    require_c_compiler()
    loaded = load_diagram(FIGURE1_SUBSYSTEMS, duration=DURATION)
    path = tmp_path_factory.mktemp("nested") / "figure1_subsystems.ssp"
    return export_ssp(loaded.diagram, path, duration=DURATION)


def native(loaded, duration: float):
    return Simulator(loaded.diagram, base_step=loaded.base_step).run(duration)


def test_the_controller_is_a_nested_system_with_its_interface(figure1_package):
    structure = read_package(str(figure1_package)).structure
    assert [c.name for c in structure.components] == ["trajectory", "arm"]
    (controller,) = structure.systems
    assert controller.name == "controller"
    assert [c.name for c in controller.components] == [
        "desired_force",
        "force_error",
        "impedance",
        "x0",
        "x0_dot",
        "x0_ddot",
        "xi",
        "xi_dot",
        "lambda_filter",
        "adaptive",
    ]
    own = {c.name: (c.kind, c.unit) for c in controller.connectors}
    assert own["xd[1]"] == ("input", "m") and own["F[2]"] == ("input", "N")
    assert own["Fa[1]"] == ("output", "N") and len(own) == 2 * 9
    # the wires through the border: to the system outside, to its own connectors inside
    outside = {str(c) for c in structure.connections}
    assert "trajectory.xd[1] -> controller.xd[1]" in outside
    assert "controller.Fa[2] -> arm.Fa[2]" in outside
    inside = {str(c) for c in controller.connections}
    assert {"x_dot[1] -> xi_dot.u1[1]", "x_dot[1] -> adaptive.x_dot[1]"} <= inside
    assert "adaptive.Fa[1] -> Fa[1]" in inside
    assert structure.component("controller.impedance").source == (
        "resources/controller.impedance.fmu"
    )
    # a subsystem's recorded output is the system's connector; a signal inside, its block's
    recorded = {(s.element, s.connector) for s in structure.recorded}
    assert {("controller", "Fa"), ("controller.impedance", "xa"), ("arm", "x")} <= recorded


def test_imported_back_it_is_the_subsystem_and_runs_as_the_native_run(figure1_package):
    original = load_diagram(FIGURE1_SUBSYSTEMS, duration=DURATION)
    loaded = load_diagram(figure1_package)
    diagram = loaded.diagram
    # the same blocks under the same scoped names, each an FMU; the hierarchy kept
    blocks = set(original.diagram.blocks) - {"recorder"}
    assert set(diagram.blocks) - {"recorder"} == blocks
    assert isinstance(diagram.blocks["controller.impedance"], FMUBlock)
    node = diagram.hierarchy.find("controller")
    assert isinstance(node.subsystem, Subsystem)
    assert list(node.inputs) == list(original.diagram.hierarchy.find("controller").inputs)
    assert [str(e) for e in node.inputs["x_dot"].flat] == [
        "controller.xi_dot.u1",
        "controller.adaptive.x_dot",
    ]
    assert loaded.recorded == list(original.diagram.recorders()["recorder"].signals)
    ours, theirs = native(loaded, loaded.duration), native(original, DURATION)
    assert set(ours.signals) == set(theirs.signals)
    for signal in theirs.signals:
        assert np.array_equal(ours[signal], theirs[signal]), signal
    assert np.ptp(theirs["arm.F"][:, 0]) == 0.0 and np.ptp(theirs["arm.x"][:, 0]) > 0.01


def test_set_reaches_a_component_inside_a_nested_system(figure1_package):
    faster = load_diagram(figure1_package, overrides={"controller.adaptive.Gamma": "2"})
    assert faster.diagram.blocks["controller.adaptive"].start_values["Gamma"] == 2
    with pytest.raises(Exception, match=r"--set controller\.nothing\.K: no component"):
        load_diagram(figure1_package, overrides={"controller.nothing.K": "5"})


#: NESTED, its loop moving (a.y = 0.5 e.y, so e.y goes 1, 0.5, 0.75, ... to 2/3); it
#: records a.z (an output of a, which is b's y) and a.b.c.m.y, three deep.
LOOP = NESTED.replace("k: {type: gain, K: 2}", "k: {type: gain, K: 2.5}")
GROUPS = {"inner": ["a.b.g", "a.b.h"]}


@pytest.fixture(scope="module")
def nested_package(tmp_path_factory):
    """The loop r -> e -> a -> d -> e through subsystems a, a.b, a.b.c, the blocks g and h
    of a.b one component (7 FMUs)."""
    require_c_compiler()
    diagram = load_text(LOOP, "nested.yaml").diagram
    path = tmp_path_factory.mktemp("nested") / "nested.ssp"
    return export_ssp(diagram, path, duration=1.0, groups=GROUPS)


def test_three_deep_with_a_group_inside_round_trips(nested_package):
    structure = read_package(str(nested_package)).structure
    assert [path for path, _ in structure.levels()] == ["", "a", "a.b", "a.b.c"]
    assert [path for path, _ in structure.all_components()] == [
        "r",
        "e",
        "d",
        "a.k",
        "a.s",
        "a.b.inner",
        "a.b.c.m",
    ]
    original = load_text(LOOP, "nested.yaml")
    loaded = load_diagram(nested_package)
    assert loaded.diagram.hierarchy.find("a.b.c").subsystem is not None
    assert loaded.recorded == ["a.z", "a.b.c.m.y"]
    ours, theirs = native(loaded, 1.0), native(original, 1.0)
    for signal in ("a.z", "a.b.c.m.y"):
        assert np.array_equal(ours[signal], theirs[signal]), signal
    assert np.ptp(theirs["a.z"]) > 0.5  # the loop moved
    assert theirs["a.z"][-1, 0] == pytest.approx(-2 * 2 / 3)


def test_a_group_may_hold_a_subsystem_then_it_is_no_system(tmp_path):
    diagram = load_text(NESTED, "nested.yaml").diagram
    components = partition(diagram, {"outer": ["r", "e", "a"]})
    assert components["outer"] == ["r", "e", *diagram.hierarchy.find("a").all_blocks()]
    assert list(components) == ["outer", "d"]
    inner = partition(diagram, GROUPS)
    assert inner["a.b.inner"] == ["a.b.g", "a.b.h"]
    assert systems(diagram, {"outer": ["r", "e", "a"]}) == set()
    assert systems(diagram, GROUPS) == {"a", "a.b", "a.b.c"}
    assert systems(diagram, {"bc": ["a.b.g", "a.b.h", "a.b.c"]}) == {"a", "a.b"}
    # the docs' examples on Figure 1
    figure1 = load_diagram(FIGURE1_SUBSYSTEMS).diagram
    ctrl = {"ctrl": ["trajectory", "controller"]}
    assert list(partition(figure1, ctrl)) == ["ctrl", "arm"] and systems(figure1, ctrl) == set()
    filters = {"filters": ["controller.impedance", "controller.lambda_filter"]}
    assert partition(figure1, filters)["controller.filters"] == filters["filters"]


def systems(diagram, groups) -> set[str]:
    """The subsystem instances that are nested systems of a package cut by ``groups``."""
    plans = [ComponentPlan(n, b, Path(n)) for n, b in partition(diagram, groups).items()]
    return _Levels(diagram, plans, {}, {}, set()).systems


@pytest.mark.parametrize(
    ("groups", "said"),
    [
        (
            {"mixed": ["r", "a.k"]},
            "--group mixed: a component is made of blocks written at one level of the diagram; "
            "these are at several: r (the top), a.k (a)",
        ),
        ({"x": ["a.q"]}, "the diagram has no block 'a.q'; its blocks are r, e, d, a.k"),
        ({"x": ["a.q"]}, "; its subsystems a, a.b, a.b.c"),
        ({"k": ["a.s"]}, "--group k: the name is that of another block of the diagram"),
    ],
)
def test_a_wrong_group_is_said_before_anything_is_compiled(groups, said):
    diagram = load_text(NESTED, "nested.yaml").diagram
    with pytest.raises(SSPExportError) as caught:
        partition(diagram, groups)
    assert said in str(caught.value)


#: Another tool's package: a nested system whose inputs feed two ports of its component
#: (so the outer output that drives them is split too), an input nothing drives (its
#: inner input keeps its start value) and an output nothing inside drives.
ANOTHER_TOOLS = """\
<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="outer"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">
  <ssd:System name="outer">
    <ssd:Elements>
      <ssd:Component name="a" source="resources/a.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y[1]" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y[2]" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="b" source="resources/b.fmu">
        <ssd:Connectors>
          <ssd:Connector name="v" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="t" kind="input"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:System name="inner">
        <ssd:Connectors>
          <ssd:Connector name="u[1]" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="u[2]" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="w" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="z" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:Elements>
          <ssd:Component name="c" source="resources/c.fmu">
            <ssd:Connectors>
              <ssd:Connector name="p" kind="input"><ssc:Real/></ssd:Connector>
              <ssd:Connector name="q" kind="input"><ssc:Real/></ssd:Connector>
              <ssd:Connector name="s" kind="input"><ssc:Real/></ssd:Connector>
              <ssd:Connector name="r" kind="output"><ssc:Real/></ssd:Connector>
            </ssd:Connectors>
          </ssd:Component>
        </ssd:Elements>
        <ssd:Connections>
          <ssd:Connection startConnector="u[1]" endElement="c" endConnector="p"/>
          <ssd:Connection startConnector="u[2]" endElement="c" endConnector="q"/>
          <ssd:Connection startConnector="w" endElement="c" endConnector="s"/>
          <ssd:Connection startElement="c" startConnector="r" endConnector="y"/>
        </ssd:Connections>
      </ssd:System>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y[1]" endElement="inner"
        endConnector="u[1]"/>
      <ssd:Connection startElement="a" startConnector="y[2]" endElement="inner"
        endConnector="u[2]"/>
      <ssd:Connection startElement="inner" startConnector="y" endElement="b" endConnector="v"/>
      <ssd:Connection startElement="inner" startConnector="z" endElement="b" endConnector="t"/>
    </ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>
"""


def test_another_tools_nested_system_is_read_as_its_ports_allow(tmp_path, capsys):
    members = {f"resources/{n}.fmu": b"not opened" for n in "abc"}
    path = write_ssp(tmp_path / "outer.ssp", ANOTHER_TOOLS, members)
    assert main(["ssp", "inspect", str(path)]) == 0
    text = capsys.readouterr().out
    assert "  system inner (nested)\n    inputs: u_1 (u[1]); u_2 (u[2])\n    outputs: y\n" in text
    assert "    outputs: y_1 (y[1]); y_2 (y[2])\n" in text  # a's y, split as inner's u is
    inside = "  component inner.c (resources/c.fmu)\n    inputs: p; q\n    outputs: r\n"
    assert inside + "    inputs not connected (at their start values): s\n" in text
    assert "    inputs: v\n    inputs not connected (at their start values): t\n" in text
    wires = text[text.index("  connections") :]
    for wire in (
        "a.y_1 -> inner.u_1",
        "a.y_2 -> inner.u_2",
        "inner.u_1 -> inner.c.p",
        "inner.u_2 -> inner.c.q",
        "inner.c.r -> inner.y",
        "inner.y -> b.v",
    ):
        assert f"    {wire}\n" in wires
    assert "inner.w" not in wires and "inner.z" not in wires and "b.t" not in wires
    assert "recorded (no record annotation: every output): a.y_1, a.y_2, inner.c.r" in text
