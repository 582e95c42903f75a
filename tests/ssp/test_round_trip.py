"""An exported package, imported and run by blocks, records what the diagram records, bit for bit.

Each FMU runs the block's generated C at the diagram's base step; the fmu
blocks of the imported diagram are scheduled as the blocks were, so the
round trip equals the native run exactly: the open loop (two components,
Fa -> arm) and the whole closed loop of Figure 1 as two components, the
controller side grouped into one FMU.
"""

from __future__ import annotations

import re
import zipfile

import numpy as np

from blocks.cli.main import main
from blocks.diagram_file import load_diagram
from blocks.engine import Simulator
from fmu.block import FMUBlock
from fmu.ssp.reader import read_package

from .conftest import CONTROLLER, FA, FIGURE1, OPEN_LOOP_DURATION, open_loop_diagram


def test_the_package_holds_the_ssd_and_one_fmu_per_block(open_loop_ssp):
    with zipfile.ZipFile(open_loop_ssp) as z:
        names = sorted(z.namelist())
        assert names == ["SystemStructure.ssd", "resources/Fa.fmu", "resources/arm.fmu"]
        assert all(
            i.compress_type in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED) for i in z.infolist()
        )
        assert max(i.extract_version for i in z.infolist()) <= 20  # SSP 1.0, 3
    structure = read_package(str(open_loop_ssp)).structure
    assert [c.name for c in structure.components] == ["Fa", "arm"]
    assert [str(c) for c in structure.connections] == [
        "Fa.y[1] -> arm.Fa[1]",
        "Fa.y[2] -> arm.Fa[2]",
    ]
    assert (structure.start_time, structure.stop_time) == (0.0, OPEN_LOOP_DURATION)
    arm = structure.component("arm")
    assert arm.connector("Fa[1]").kind == "input" and arm.connector("Fa[1]").unit == "N"
    assert arm.connector("x[2]").kind == "output" and arm.connector("x[2]").unit == "m"
    values = {p.name: p.value for p in arm.parameters}
    assert values["ke"] == 2000.0 and values["x1e"] == 0.65  # the diagram's, not the defaults
    assert structure.units["N"].exponents[:3] == (1, 1, -2)  # kg m s^-2
    assert [(s.element, s.connector) for s in structure.recorded] == [
        ("arm", "x"),
        ("arm", "q"),
        ("arm", "qd"),
        ("arm", "F"),
    ]


def test_the_imported_open_loop_equals_the_native_run(open_loop_ssp):
    native = Simulator(open_loop_diagram()).run(OPEN_LOOP_DURATION)
    loaded = load_diagram(open_loop_ssp)  # through the blocks.diagram_formats entry point
    assert loaded.duration == OPEN_LOOP_DURATION
    assert isinstance(loaded.diagram.blocks["arm"], FMUBlock)
    assert loaded.diagram.blocks["arm"].dt == 0.001
    imported = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    assert loaded.recorded == ["arm.x", "arm.q", "arm.qd", "arm.F"]
    for signal in loaded.recorded:
        assert np.array_equal(imported[signal], native[signal]), signal
    assert np.ptp(native["arm.F"][:, 0]) > 1.0  # the arm reached the wall: ke mattered


def test_figure1_as_two_components_equals_the_native_closed_loop(figure1_ssp):
    native_file = load_diagram(FIGURE1, duration=2.0)
    native = Simulator(native_file.diagram, base_step=native_file.base_step).run(2.0)
    loaded = load_diagram(figure1_ssp)
    assert sorted(b for b in loaded.diagram.blocks if b != "recorder") == ["arm", "ctrl"]
    imported = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    for port in ("x", "x_dot", "q", "qd", "F"):
        assert np.array_equal(imported[f"arm.{port}"], native[f"arm.{port}"]), port
    # Inside the group, a recorded output is the group's port block_port.
    for signal in ("controller.Fa", "impedance.xa", "lambda_filter.v"):
        block, port = signal.split(".")
        assert block in CONTROLLER.split(",")
        assert np.array_equal(imported[f"ctrl.{block}_{port}"], native[signal]), signal


def test_blocks_run_runs_a_package(open_loop_ssp, tmp_path, capsys):
    out = tmp_path / "results"
    assert main(["run", str(open_loop_ssp), "--out", str(out), "--no-plots"]) == 0
    assert "open_arm: completed, 1 s simulated" in capsys.readouterr().out
    saved = np.load(out / "results.npz")
    assert {"arm.x", "arm.q", "arm.qd", "arm.F"} <= set(saved.files)
    assert len(saved["t"]) == 1001
    # the package is kept with the results as what it is, a zip named .ssp
    assert zipfile.is_zipfile(out / "diagram.ssp") and not (out / "diagram.yaml").exists()


def test_set_overrides_a_bound_value(open_loop_ssp):
    stiff = load_diagram(open_loop_ssp, overrides={"arm.ke": "8000"}, duration=0.8)
    assert stiff.diagram.blocks["arm"].start_values["ke"] == 8000
    a = Simulator(stiff.diagram).run(0.8)["arm.F"]
    b = Simulator(load_diagram(open_loop_ssp, duration=0.8).diagram).run(0.8)["arm.F"]
    assert np.max(np.abs(a - b)) > 1.0


def test_export_and_inspect_from_the_command_line(tmp_path, capsys):
    from tests.fmu.native_tools import require_c_compiler

    require_c_compiler()
    diagram = tmp_path / "open.yaml"
    diagram.write_text(
        "name: push\nduration: 0.2\nblocks:\n"
        "  Fa: {type: constant, value: [3.0, 12.0]}\n"
        "  arm: {type: two_link_arm}\n"
        "connections: [Fa.y -> arm.Fa]\nrecord: [arm.x]\n"
    )
    package = tmp_path / "push.ssp"
    assert main(["ssp", "export", str(diagram), "-o", str(package), "--group", "all=Fa,arm"]) == 0
    assert main(["ssp", "check", str(package)]) == 0
    assert "valid SSP 1.0; 1 components" in capsys.readouterr().out
    assert main(["ssp", "inspect", str(package)]) == 0
    text = capsys.readouterr().out
    assert "component all (resources/all.fmu)" in text and "arm.ke=" in text
    loaded = load_diagram(package)
    assert loaded.recorded == ["all.arm_x"]
    assert "  recorded: all.arm_x\n" in text  # as the results name it (it said all.arm.x)
    outputs = [p.name for p in loaded.diagram.blocks["all"].output_ports]
    (line,) = [row for row in text.splitlines() if row.startswith("    outputs: ")]
    assert re.sub(r" \([^)]*\)", "", line) == f"    outputs: {'; '.join(outputs)}"


def test_connections_across_array_order_become_ports_of_their_own(open_loop_ssp, tmp_path):
    """Fa.y[1] -> arm.Fa[2], Fa.y[2] -> arm.Fa[1]: ports y_1, y_2, Fa_1, Fa_2, wired crosswise."""
    with zipfile.ZipFile(open_loop_ssp) as z:
        members = {n: z.read(n) for n in z.namelist()}
    ssd = members["SystemStructure.ssd"].decode()
    ssd = ssd.replace('endConnector="Fa[1]"', 'endConnector="@"')
    ssd = ssd.replace('endConnector="Fa[2]"', 'endConnector="Fa[1]"').replace("@", "Fa[2]")
    members["SystemStructure.ssd"] = ssd.encode()
    crossed = tmp_path / "crossed.ssp"
    with zipfile.ZipFile(crossed, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    loaded = load_diagram(crossed, duration=0.3)
    assert [p.name for p in loaded.diagram.blocks["Fa"].output_ports] == ["y_1", "y_2"]
    assert [p.name for p in loaded.diagram.blocks["arm"].input_ports] == ["Fa_1", "Fa_2"]
    got = Simulator(loaded.diagram).run(0.3)
    want = Simulator(open_loop_diagram(fa=FA[::-1])).run(0.3)
    assert np.array_equal(got["arm.x"], want["arm.x"])
