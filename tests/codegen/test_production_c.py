"""The generated C checked like production C, built as a user builds it, and from the command line.

Figure 1's controller, in double and in float: ``-std=c99 -Wall -Wextra -Wpedantic
-Werror`` with gcc and with clang (where installed), the float code with
``-Wdouble-promotion`` too (no double left); a cross-compile for Cortex-M
(``arm-none-eabi-gcc``, installed by .ci/run) without a warning. The object needs
nothing but libm (no allocation, no I/O) and has no mutable static data (``nm``).
The Makefile and CMakeLists.txt build the example main, which runs the part on a CSV.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from blocks.cli.common import shipped_diagram
from blocks.cli.main import main
from blocks.codegen.generate import generate_c
from blocks.codegen.group import selected_names
from blocks.diagram_file import load_diagram
from blocks.engine import ops

from .c_tools import ARM_TARGETS, STRICT, arm_gcc, clang, compile_c, gcc

#: What the part's object may call: libm, and nothing of the C library else (gcc makes one
#: sincos of a sin and a cos of the same angle).
LIBM = {*ops.UNARY, *ops.BINARY, "pow", "fmod", "copysign", "sincos"}


@pytest.fixture(scope="module", params=["double", "float"])
def controller(request, tmp_path_factory):
    """Figure 1's controller side generated into a folder, in each precision."""
    loaded = load_diagram(shipped_diagram("figure1.yaml"))
    folder = tmp_path_factory.mktemp(f"controller-{request.param}")
    generate_c(
        loaded.diagram,
        selected_names(loaded.diagram, without="arm"),
        folder,
        name="controller",
        base_step=loaded.base_step,
        precision=request.param,
    )
    return folder, request.param


def _strict(precision: str) -> list[str]:
    return [*STRICT, *(["-Wdouble-promotion"] if precision == "float" else [])]


@pytest.mark.parametrize("which", ["gcc", "clang"])
def test_the_controller_compiles_without_a_warning(controller, which):
    folder, precision = controller
    cc = gcc() if which == "gcc" else clang()
    printed = compile_c(cc, [*_strict(precision), "-c", "controller.c"], folder)
    assert printed == ""
    compile_c(cc, [*_strict(precision), "-c", "example_main.c"], folder)


def test_the_controller_cross_compiles_for_a_cortex_m_without_a_warning(controller):
    folder, precision = controller
    cc = arm_gcc()
    out = folder / f"controller-{precision}-arm.o"
    printed = compile_c(
        cc,
        [*ARM_TARGETS[precision], *_strict(precision), "-c", "-o", str(out), "controller.c"],
        folder,
    )
    assert printed == ""
    assert out.stat().st_size > 0


def test_the_object_calls_only_libm_and_has_no_mutable_static_data(controller):
    folder, precision = controller
    compile_c(gcc(), [*_strict(precision), "-c", "controller.c"], folder)
    if shutil.which("nm") is None:
        pytest.skip("nm (binutils) is not installed")
    symbols = subprocess.run(
        ["nm", "controller.o"], cwd=folder, capture_output=True, text=True, check=True
    ).stdout.split("\n")
    undefined = {line.split()[-1] for line in symbols if line.strip().startswith("U ")}
    suffix = "f" if precision == "float" else ""
    assert undefined <= {f"{f}{suffix}" for f in LIBM}, undefined
    kinds = {line.split()[-2] for line in symbols if len(line.split()) == 3}
    assert not kinds & set("BbCG"), symbols  # no .bss or common symbols
    sections = subprocess.run(
        ["size", "-A", "controller.o"], cwd=folder, capture_output=True, text=True, check=True
    ).stdout.split("\n")
    sizes = {line.split()[0]: int(line.split()[1]) for line in sections if line.startswith(".")}
    assert sizes.get(".data", 0) == sizes.get(".bss", 0) == 0, sizes  # (.data.rel.ro: const)
    defined = {line.split()[-1] for line in symbols if line.split()[-2:-1] == ["T"]}
    assert defined == {
        "controller_init",
        "controller_step",
        "controller_status_block",
        "controller_status_text",
        "controller_program_",
    }


def test_the_makefile_and_cmake_build_the_example_main_which_runs_a_csv(controller, tmp_path):
    folder, precision = controller
    gcc()
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    build = tmp_path / "make"
    shutil.copytree(folder, build)
    done = subprocess.run(["make"], cwd=build, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = 50
    columns = (build / "example_main.c").read_text().split("input_columns[] = {")[1]
    names = [c.strip().strip('"') for c in columns.split("}")[0].split(",")]
    table = np.column_stack([np.arange(rows) * 0.001, np.full((rows, len(names)), 0.1)])
    header = ",".join(["t", *names])
    np.savetxt(build / "in.csv", table, fmt="%.17g", delimiter=",", header=header, comments="")
    ran = subprocess.run(
        ["./example_main", "in.csv", "out.csv"], cwd=build, capture_output=True, text=True
    )
    assert ran.returncode == 0, ran.stderr
    out = (build / "out.csv").read_text().splitlines()
    assert out[0].startswith("t,controller.Fa[1]") or "controller.Fa[1]" in out[0]
    assert len(out) == rows + 1
    bad = build / "bad.csv"
    bad.write_text("t,nope\n0,1\n")
    refused = subprocess.run(["./example_main", "bad.csv", "o.csv"], cwd=build, capture_output=True)
    assert refused.returncode == 2 and b"the first line must be t," in refused.stderr
    if shutil.which("cmake") is None or precision == "float":
        return
    cmake = tmp_path / "cmake"
    done = subprocess.run(
        ["cmake", "-S", str(folder), "-B", str(cmake)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr
    done = subprocess.run(["cmake", "--build", str(cmake)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (cmake / "example_main").exists()


def test_blocks_codegen_and_blocks_sil_on_the_command_line(tmp_path, capsys):
    gcc()
    diagram = str(shipped_diagram("pid_multirate.yaml"))
    out = tmp_path / "loop"
    assert main(["codegen", diagram, "--without", "plant", "--name", "loop", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "wrote loop.h, loop.c, example_main.c, Makefile, CMakeLists.txt" in printed
    assert sorted(p.name for p in out.iterdir()) == [
        "CMakeLists.txt",
        "Makefile",
        "example_main.c",
        "loop.c",
        "loop.h",
    ]
    assert main(["sil", diagram, "--without", "plant", "--duration", "1"]) == 0
    printed = capsys.readouterr().out
    assert "1001 of 1001 steps run in C" in printed and "limit.y" in printed
    assert "bit-equal" in printed and "differs" not in printed
    assert "time per step: median" in printed and "footprint: instance" in printed


def test_the_command_line_refuses_a_block_that_cannot_be_generated_naming_it(tmp_path, capsys):
    path = tmp_path / "d.yaml"
    path.write_text(
        "name: d\nbase_step: 0.01\nblocks:\n  lag:\n    type: transfer_fcn\n    num: [1]\n"
        "    den: [1, 1]\n  k:\n    type: gain\n    K: 2\nconnections:\n  - lag.y -> k.u\n"
        "  - k.y -> lag.u\n"
    )
    code = main(["codegen", str(path), "--blocks", "k,lag", "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert f"{path}:4:" in err and "block 'lag' is continuous" in err, err
    assert "Traceback" not in err and not (tmp_path / "out" / "d_part.c").exists()
    assert main(["codegen", str(path), "-o", str(tmp_path / "o")]) == 2
    assert "name the block (BLOCK), or the blocks" in capsys.readouterr().err
