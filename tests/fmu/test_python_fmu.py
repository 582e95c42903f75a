"""Any Python block through pythonfmu: a valid FMU that runs in a Python host with blocks."""

from __future__ import annotations

import control
import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from blocks.library import LTI, Gain
from fmu.block import FMUBlock
from fmu.errors import FMUExportError
from fmu.export.python_fmu import export_python_fmu

from .arm_fmus import FA, native_arm, open_loop


@pytest.fixture(scope="module")
def python_arm(tmp_path_factory):
    return export_python_fmu(native_arm(), "arm", tmp_path_factory.mktemp("py") / "arm_py.fmu")


def test_the_python_fmu_validates_and_runs_in_fmpy_like_the_block(python_arm):
    assert validate_fmu(str(python_arm)) == []
    result = simulate_fmu(
        str(python_arm),
        stop_time=0.5,
        step_size=1e-3,
        output_interval=1e-3,
        start_values={"Fa[1]": FA[0], "Fa[2]": FA[1]},
        output=["x[1]", "x[2]"],
    )
    native = open_loop(native_arm(), 0.5)["arm.x"]
    got = np.column_stack([result["x[1]"], result["x[2]"]])
    assert np.max(np.abs(got - native)) < 1e-12


def test_a_feedthrough_block_answers_for_the_inputs_just_set(tmp_path):
    path = export_python_fmu(Gain(2.5), "gain", tmp_path / "gain.fmu")
    block = FMUBlock(str(path), dt=0.1)
    assert [p.name for p in block.input_ports] == ["u"]
    assert block.output(0.0, (0,), [(4.0,)]) == ((10.0,),)
    block.close()


def test_parameters_that_are_not_plain_values_are_refused(tmp_path):
    lti = LTI(control.tf([1.0], [1.0, 1.0]), dt=0.01)
    with pytest.raises(FMUExportError, match="must be plain values"):
        export_python_fmu(lti, "filter", tmp_path / "lti.fmu")


def test_the_command_line_exports_through_pythonfmu(tmp_path, capsys):
    from .test_figure1_fmu import DIAGRAMS, export_command

    out = tmp_path / "arm_py.fmu"
    assert (
        export_command("export", str(DIAGRAMS / "figure1.yaml"), "arm", "-o", str(out), "--python")
        == 0
    )
    assert "pythonfmu, needs a Python host" in capsys.readouterr().out
    assert validate_fmu(str(out)) == []
    assert (
        export_command(
            "export",
            str(DIAGRAMS / "figure1.yaml"),
            "arm",
            "-o",
            str(out),
            "--python",
            "--fmi-version",
            "3.0",
        )
        == 2
    )
    assert "FMI 2.0 only" in capsys.readouterr().err
