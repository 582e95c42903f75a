"""Sub-diagrams exported as one FMU: their multi-rate schedule, open ports and dependencies.

diagrams/pid_multirate.yaml runs a PID at 10 ms against a plant at 1 ms. Its
controller side (reference, error sum, PID, saturation) exported as one FMU and
the plant as another, run as two fmu blocks, equal the native run; the whole
loop as one FMU with no inputs equals it at every communication step of 10 ms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from blocks.diagram_file import load_diagram
from blocks.engine import Diagram, Simulator
from fmu.block import FMUBlock
from fmu.errors import FMUExportError
from fmu.export import export_fmu, export_group_fmu, interface

from .native_tools import require_c_compiler

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"
CONTROLLER = ["reference", "error", "pid", "limit"]


@pytest.fixture(scope="module")
def multirate():
    loaded = load_diagram(DIAGRAMS / "pid_multirate.yaml")
    native = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    return loaded, native


@pytest.fixture(scope="module")
def fmus(tmp_path_factory, multirate):
    require_c_compiler()
    loaded, _ = multirate
    root = tmp_path_factory.mktemp("multirate")
    return {
        "controller": export_group_fmu(
            loaded.diagram, CONTROLLER, root / "controller.fmu", model_name="controller"
        ),
        "plant": export_fmu(loaded.diagram, "plant", root / "plant.fmu", fmi_version="3.0"),
        "loop": export_group_fmu(
            loaded.diagram, [*CONTROLLER, "plant"], root / "loop.fmu", model_name="loop"
        ),
    }


def test_the_open_ports_are_the_variables():
    loaded = load_diagram(DIAGRAMS / "pid_multirate.yaml")
    found = interface(loaded.diagram, CONTROLLER)
    inputs = [v.name for v in found.variables if v.causality == "input"]
    outputs = [v.name for v in found.variables if v.causality == "output"]
    assert inputs == ["error.u2[1]"]  # the plant's output, from outside the group
    # limit.y feeds the plant (outside) and is recorded; reference.y is recorded
    assert outputs == ["reference.y[1]", "limit.y[1]"]
    assert found.base_step == 0.001
    lower = next(v for v in found.variables if v.name == "limit.lower")
    assert lower.causality == "parameter" and lower.start == -10.0


def test_two_fmus_in_blocks_equal_the_native_multirate_loop(multirate, fmus):
    loaded, native = multirate
    d = Diagram("two_fmus")
    d.add("controller", FMUBlock(str(fmus["controller"]), dt=0.001))
    d.add("plant", FMUBlock(str(fmus["plant"]), dt=0.001))
    d.connect("controller.limit_y", "plant.u")
    d.connect("plant.y", "controller.error_u2")
    d.record("plant.y", "controller.limit_y")
    co = Simulator(d).run(loaded.duration)
    assert np.ptp(native["limit.y"]) > 1.0  # the PID acts
    assert np.max(np.abs(co["plant.y"] - native["plant.y"])) == 0.0
    assert np.max(np.abs(co["controller.limit_y"] - native["limit.y"])) == 0.0


def test_the_loop_as_one_fmu_steps_ten_ticks_at_a_time(multirate, fmus):
    loaded, native = multirate
    d = Diagram("loop")
    d.add("loop", FMUBlock(str(fmus["loop"]), dt=0.01))
    d.record("loop.plant_y")
    co = Simulator(d).run(loaded.duration)
    assert np.array_equal(co["loop.plant_y"], native["plant.y"][::10])


def test_each_output_declares_the_inputs_it_depends_on(fmus):
    md = read_model_description(str(fmus["controller"]))
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    # the saturated PID output reads the error through the PID's direct feedthrough (tustin)
    assert deps == {"reference.y[1]": [], "limit.y[1]": ["error.u2[1]"]}
    plant = read_model_description(str(fmus["plant"]))
    assert all(u.dependencies == [] for u in plant.outputs)  # a strictly proper plant


def test_a_communication_step_off_the_base_step_fails_the_step(fmus):
    block = FMUBlock(str(fmus["plant"]), dt=0.0015)
    with pytest.raises(Exception, match="not a whole multiple of the model's base step 0.001"):
        block.update(0.0, block.initial_state(), [(0.0,)])


def test_what_cannot_be_exported_is_refused_with_the_block_named(tmp_path):
    loaded = load_diagram(DIAGRAMS / "pid_multirate.yaml")
    with pytest.raises(FMUExportError, match="has no block 'nope'"):
        export_group_fmu(loaded.diagram, ["error", "nope"], tmp_path / "x.fmu")
    with pytest.raises(FMUExportError, match="'recorder' is a recorder"):
        export_group_fmu(loaded.diagram, ["recorder"], tmp_path / "x.fmu")
    continuous = load_diagram(DIAGRAMS / "figure1_continuous.yaml").diagram
    with pytest.raises(FMUExportError, match="'arm' is continuous"):
        export_fmu(continuous, "arm", tmp_path / "x.fmu")
    assert list(tmp_path.iterdir()) == []
