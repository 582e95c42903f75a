"""The arm exported as a native FMU: valid, self-describing, rebuildable, equal to the block.

The FMU runs the C generated from the block's traced output and update (RK4, the
block's substeps per communication step), so it computes what the block does.
"""

from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from blocks.errors import SimulationError
from fmu.block import FMUBlock
from fmu.errors import FMUExportError
from fmu.export import export_fmu

from .arm_fmus import FA, SIGNALS, native_arm, open_loop
from .native_tools import compiler


def test_fmpy_validate_passes(arm_fmu):
    assert validate_fmu(str(arm_fmu)) == []
    done = subprocess.run(
        [sys.executable, "-m", "fmpy", "validate", str(arm_fmu)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_variables_carry_the_blocks_names_units_and_descriptions(arm_fmu):
    md = read_model_description(str(arm_fmu))
    block = native_arm()
    by_name = {v.name: v for v in md.modelVariables}
    for port in block.input_ports + block.output_ports:
        for i in range(port.width):
            v = by_name[f"{port.name}[{i + 1}]"]
            assert v.unit == port.unit
            assert v.description.startswith(port.description)
            assert v.causality == ("input" if port in block.input_ports else "output")
    assert by_name["ke"].unit == "N/m" and float(by_name["ke"].start) == block.ke
    assert by_name["be"].unit == "N.s/m" and "damping" in by_name["be"].description.lower()
    # Structure (wall, substeps, dt) and values used through products (l1, l2, m1, m2) are
    # not FMU parameters: they keep the diagram's values.
    assert not {"wall", "substeps", "dt", "l1", "m2"} & set(by_name)
    assert {"g", "x1e", "ke", "be", "min_det"} <= set(by_name)
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feedthrough


def test_start_values_in_the_description_are_what_the_binary_starts_with(arm_fmu):
    md = read_model_description(str(arm_fmu))
    reals = [
        v for v in md.modelVariables if v.causality == "parameter" and v.type in ("Real", "Float64")
    ]
    block = FMUBlock(str(arm_fmu), dt=0.001, outputs=[v.name for v in reals])
    values = block.output(0.0, (0,), [(0.0, 0.0)])
    block.close()
    assert [p[0] for p in values] == [float(v.start) for v in reals]


def test_the_sources_inside_rebuild_the_binary(arm_fmu, tmp_path):
    with zipfile.ZipFile(arm_fmu) as z:
        z.extractall(tmp_path)
    build = ET.parse(tmp_path / "sources" / "buildDescription.xml").getroot()
    config = build.find("BuildConfiguration")
    files = [f.get("name") for f in config.iter("SourceFile")]
    assert "model_program.c" in files  # the generated programs ship, no copy of the dynamics
    generated = (tmp_path / "sources" / "model_program.c").read_text()
    assert "GENERATED" in generated
    lib = tmp_path / "rebuilt.so"
    subprocess.run(
        [
            compiler(),
            "-shared",
            "-fPIC",
            "-std=c99",
            f"-I{tmp_path / 'sources'}",
            "-o",
            str(lib),
            *[str(tmp_path / "sources" / f) for f in files],
            "-lm",
        ],
        check=True,
    )
    shipped = next((tmp_path / "binaries").rglob("arm.so"))
    lib.replace(shipped)  # the FMU with the rebuilt binary runs like the shipped one
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for f in sorted(tmp_path.rglob("*")):
            if f.is_file() and f.suffix != ".fmu" and f != rebuilt:
                z.write(f, f.relative_to(tmp_path).as_posix())
    a = open_loop(FMUBlock(str(arm_fmu), dt=0.001), 0.2)["arm.x"]
    b = open_loop(FMUBlock(str(rebuilt), dt=0.001), 0.2)["arm.x"]
    assert np.array_equal(a, b)


def test_the_fmu_block_equals_the_native_block(arm_fmu):
    native = open_loop(native_arm())
    fmu = open_loop(FMUBlock(str(arm_fmu), dt=0.001))
    assert native["arm.F"][:, 0].min() < -1.0  # the run reaches the wall
    for s in SIGNALS:
        assert np.max(np.abs(native[f"arm.{s}"] - fmu[f"arm.{s}"])) < 1e-12, s


def test_parameters_set_by_the_importer_change_the_run(arm_fmu):
    native = open_loop(native_arm(ke=2000.0, be=5.0, x1e=0.6), 2.0)
    fmu = open_loop(
        FMUBlock(str(arm_fmu), dt=0.001, start_values={"ke": 2000.0, "be": 5.0, "x1e": 0.6}),
        2.0,
    )
    assert native["arm.F"][:, 0].min() < -1.0  # the run reaches the moved wall
    assert np.max(np.abs(native["arm.x"] - fmu["arm.x"])) < 1e-12


def test_fmpy_simulate_fmu_runs_it(arm_fmu):
    result = simulate_fmu(
        str(arm_fmu),
        stop_time=1.0,
        step_size=1e-3,
        output_interval=1e-3,
        start_values={"Fa[1]": FA[0], "Fa[2]": FA[1]},
        output=["x[1]", "x[2]"],
    )
    native = open_loop(native_arm(), 1.0)["arm.x"]
    assert len(result) == len(native)
    got = np.column_stack([result["x[1]"], result["x[2]"]])
    assert np.max(np.abs(got - native)) < 1e-12


def test_a_singular_configuration_fails_do_step_with_the_fmus_message(arm_fmu):
    # A large force stretches the arm out (the wall moved out of reach): the block's guard
    # |det J| < min_det stops the FMU's step at the same tick as the native block.
    from blocks.engine import Diagram, Simulator
    from blocks.library import Constant

    times = []
    far = {"x1e": 10.0}
    for arm in (native_arm(**far), FMUBlock(str(arm_fmu), dt=0.001, start_values=far)):
        d = Diagram()
        d.add("Fa", Constant([100.0, 100.0]))
        d.add("arm", arm)
        d.connect("Fa.y", "arm.Fa")
        d.record("arm.x")
        with pytest.raises(SimulationError, match="singular") as error:
            Simulator(d).run(2.0)
        times.append(error.value.time)
    assert re.search(r"arm.fmu: fmi[23]DoStep returned status Error \(3\)", str(error.value))
    assert times[0] == times[1] > 0.1


def test_exporting_a_block_that_does_not_trace_is_refused(tmp_path):
    from blocks.library.callable_block import FunctionBlock

    user = FunctionBlock(lambda t, u: (u,), inputs={"u": 1}, outputs={"y": 1}, dt=0.01)
    with pytest.raises(FMUExportError, match="'f' does not trace"):
        export_fmu(user, "f", tmp_path / "f.fmu")
    assert not (tmp_path / "f.fmu").exists()


def test_a_missing_compiler_is_named_and_nothing_is_written(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-cc")
    with pytest.raises(FMUExportError, match="no C compiler 'no-such-cc'"):
        export_fmu(native_arm(), "arm", tmp_path / "arm.fmu")
    assert list(tmp_path.iterdir()) == []


def test_a_compiler_error_is_reported_with_its_output(tmp_path, monkeypatch):
    fake = tmp_path / "fakecc"
    fake.write_text("#!/bin/sh\necho 'arm_model.c:1: error: broken' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    with pytest.raises(FMUExportError, match=r"compiling the FMU of 'arm' failed:\n.*broken"):
        export_fmu(native_arm(), "arm", tmp_path / "out" / "arm.fmu")
    assert not (tmp_path / "out" / "arm.fmu").exists()
