"""Figure 1 as two exported FMUs, the controller side and the arm, in blocks and in other masters.

blocks runs the controller side's direct feedthrough (q to Fa) within each tick,
so diagrams/figure1_two_fmus.yaml equals figure1.yaml. ecos and libcosim are
Jacobi masters: every FMU steps with the others' outputs of the previous
exchange, which delays a loop through a direct-feedthrough FMU by one step.
diagrams/figure1_delayed.yaml has that delay in the diagram (the `actuation`
block, exported with the controller side), so neither FMU has direct
feedthrough and both masters run it as blocks does, without Python.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from blocks.diagram_file import load_diagram
from blocks.engine import Simulator
from blocks.engine.diagram import Diagram
from fmu.export import export_fmu, export_group_fmu, interface
from fmu.ssp.writer import export_ssp

from .native_tools import require_c_compiler, require_ecospy, run_ecos_host

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"
#: Long enough to reach the wall (about 5 s) and push on it.
DURATION = 6.0
STEP = 0.001


def run(loaded, duration=DURATION):
    return Simulator(loaded.diagram, base_step=loaded.base_step).run(duration)


def controller_side(diagram: Diagram) -> list[str]:
    return [n for n, b in diagram.blocks.items() if n != "arm" and b.type_name != "recorder"]


@pytest.fixture(scope="module")
def figure1_fmus(tmp_path_factory):
    """build/controller_side.fmu and build/arm.fmu of figure1.yaml, in a working folder."""
    require_c_compiler()
    root = tmp_path_factory.mktemp("two_fmus")
    diagram = load_diagram(DIAGRAMS / "figure1.yaml").diagram
    names = controller_side(diagram)
    export_group_fmu(
        diagram, names, root / "build" / "controller_side.fmu", "2.0", "controller_side"
    )
    export_fmu(diagram, "arm", root / "build" / "arm.fmu")
    return root


@pytest.fixture(scope="module")
def delayed():
    """figure1_delayed.yaml, its native run and its two FMUs (FMI 2.0)."""
    require_c_compiler()
    loaded = load_diagram(DIAGRAMS / "figure1_delayed.yaml")
    return loaded, run(loaded)


@pytest.fixture(scope="module")
def delayed_fmus(tmp_path_factory, delayed):
    loaded, _ = delayed
    root = tmp_path_factory.mktemp("delayed_fmus")
    names = controller_side(loaded.diagram)
    ctrl = export_group_fmu(loaded.diagram, names, root / "controller_side.fmu", "2.0",
                            "controller_side")  # fmt: skip
    arm = export_fmu(loaded.diagram, "arm", root / "arm.fmu")
    return ctrl, arm, cut_connections(loaded.diagram, names)


@pytest.fixture(scope="module")
def delayed_ssp(tmp_path_factory, delayed):
    """figure1_delayed.yaml as an SSP package: the controller side and the arm."""
    loaded, _ = delayed
    path = tmp_path_factory.mktemp("delayed_ssp") / "figure1_delayed.ssp"
    side = {"controller_side": controller_side(loaded.diagram)}
    return export_ssp(loaded.diagram, path, duration=DURATION, groups=side)


def cut_connections(diagram: Diagram, names: list[str]) -> list[tuple[str, str]]:
    """The diagram's connections between the two FMUs, as (output, input) 'instance::variable'."""
    side = interface(diagram, names)
    arm = interface(diagram, ["arm"])
    links = []
    for v in side.variables:
        if v.causality == "input":
            driver = diagram.driver(type(diagram.connections[0].target)(v.block, v.port))
            links.append((f"arm::{driver.port}[{v.index}]", f"controller_side::{v.name}"))
    for v in arm.variables:
        if v.causality == "input":
            driver = diagram.driver(type(diagram.connections[0].target)("arm", v.port))
            out = f"{driver.block}.{driver.port}[{v.index}]"
            links.append((f"controller_side::{out}", f"arm::{v.name}"))
    return links


def test_blocks_runs_the_two_fmus_as_the_native_figure1(figure1_fmus):
    native = run(load_diagram(DIAGRAMS / "figure1.yaml"))
    (figure1_fmus / "diagrams").mkdir(exist_ok=True)
    shutil.copy(DIAGRAMS / "figure1_two_fmus.yaml", figure1_fmus / "diagrams")
    co = run(load_diagram(figure1_fmus / "diagrams" / "figure1_two_fmus.yaml"))
    assert native["arm.F"][:, 0].min() < -1.0  # the run reaches the wall
    for ours, theirs in (
        ("arm.x", "arm.x"),
        ("arm.F", "arm.F"),
        ("controller.theta_hat", "controller_side.controller_theta_hat"),
        ("controller.Fa", "controller_side.controller_Fa"),
    ):
        assert np.max(np.abs(native[ours] - co[theirs])) <= 1e-9, ours


def test_ecos_runs_the_delayed_split_as_blocks_does(delayed, delayed_fmus):
    ecospy = require_ecospy()
    (_, native), (ctrl, arm, links) = delayed, delayed_fmus
    ecospy.EcosLib.set_log_level("err")
    structure = ecospy.EcosSimulationStructure()
    structure.add_model("controller_side", str(ctrl))
    structure.add_model("arm", str(arm))
    for source, sink in links:
        structure.make_real_connection(source, sink)
    steps = round(DURATION / STEP)
    rows = []
    with ecospy.EcosSimulation(structure=structure, step_size=STEP) as sim:
        sim.init()
        for k in range(steps + 1):
            if k:
                sim.step(1)
            rows.append([sim.get_real(f"arm::x[{i}]") for i in (1, 2)])
        sim.terminate()
    assert native["arm.F"][:, 0].min() < -1.0
    assert np.max(np.abs(np.array(rows) - native["arm.x"])) <= 1e-9


def test_libcosim_runs_the_delayed_split_as_blocks_does(delayed, delayed_fmus):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    (_, native), (ctrl, arm, links) = delayed, delayed_fmus
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=round(STEP * 1e9))
    index = {
        name: execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
        for name, path in (("controller_side", ctrl), ("arm", arm))
    }
    refs = {
        name: {_text(v.name): v.reference for v in execution.slave_variables(i)}
        for name, i in index.items()
    }
    for source, sink in links:
        (a, x), (b, y) = source.split("::"), sink.split("::")
        execution.connect_real_variables(index[a], refs[a][x], index[b], refs[b][y])
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer=observer)
    x_refs = [refs["arm"][f"x[{i}]"] for i in (1, 2)]
    for ref in x_refs:
        observer.start_time_series(index["arm"], ref, CosimVariableType.REAL)
    steps = round(DURATION / STEP)
    assert execution.step(steps)
    series = [observer.time_series_real_samples(index["arm"], r, 0, steps + 1) for r in x_refs]
    # (times in ns, step numbers, values), one sample per step from t = 0.
    at = np.rint(np.array(series[0][0]) * 1e-9 / STEP).astype(int)
    got = np.column_stack([values for _, _, values in series])
    assert len(at) >= steps and at[0] == 0 and np.all(np.diff(at) == 1)
    assert np.max(np.abs(got - native["arm.x"][at])) <= 1e-9


def _text(name) -> str:
    return name.decode() if isinstance(name, bytes) else str(name)


def test_the_ecos_command_line_host_runs_the_delayed_package(delayed, delayed_ssp, tmp_path):
    _, native = delayed
    steps, got = run_ecos_host(delayed_ssp, tmp_path, STEP, DURATION, ["arm::x[1]", "arm::x[2]"])
    assert len(steps) >= round(DURATION / STEP) and steps[0] == 0
    # The host prints 6 significant digits (|x| < 1 m): equal to that rounding.
    assert np.max(np.abs(got - native["arm.x"][steps])) <= 5.1e-7


def test_libcosim_runs_the_delayed_package(delayed, delayed_ssp):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    _, native = delayed
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(delayed_ssp), step_size=round(STEP * 1e9))
    arm = execution.slave_index_from_instance_name("arm")
    refs = {_text(v.name): v.reference for v in execution.slave_variables(arm)}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    done = 0
    for step in (1000, 5000, 5500, 6000):  # before the wall, at contact, pushing on it
        assert execution.step(step - done)
        done = step
        got = observer.last_real_values(arm, [refs["x[1]"], refs["x[2]"]])
        assert np.max(np.abs(np.array(got) - native["arm.x"][step])) <= 1e-9
