"""The sources an exported FMU ships are complete, warning-free C99 that rebuilds the same FMU.

For a single block (a PID), a group (Figure 1's controller side, eleven blocks)
and the arm of diagrams/figure1.yaml, in FMI 2.0 and 3.0:

- every C file that ``sources/buildDescription.xml`` lists is in ``sources/``,
  and every C file there is listed; each compiles on its own with
  ``gcc -std=c99 -Wall -Wextra -Werror -c`` (and with ``-O2 -Wpedantic``, whose
  analysis finds more), without an include path: the sources are self-contained;
- fmpy rebuilds the binary from the sources alone (``fmpy.build.build_platform_binary``,
  what ``fmpy compile`` runs: CMake, here with all warnings as errors), and the
  rebuilt FMU gives the shipped one's outputs over 100 steps;
- ``python -m fmpy validate`` accepts the FMU.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import create_zip_archive

from blocks.diagram_file import load_diagram
from blocks.engine import Diagram, Simulator
from blocks.engine.block import Block
from blocks.library import block_class
from fmu.block import FMUBlock
from fmu.export import export_fmu, export_group_fmu

from .native_tools import REQUIRE_ENV, compiler, require_c_compiler

FIGURE1 = Path(__file__).resolve().parents[2] / "diagrams" / "figure1.yaml"
STEPS = 100
WARNINGS = (
    ("-std=c99", "-Wall", "-Wextra", "-Werror"),
    ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror"),
)


def _pid(version: str, path: Path) -> tuple[Path, float]:
    pid = block_class("pid")(Kp=2.0, Ki=1.5, Kd=0.05, Tf=0.05, dt=0.01, lower=-1.5, upper=1.2)
    return export_fmu(pid, "pid", path, version), 0.01


def _controller_side(version: str, path: Path) -> tuple[Path, float]:
    loaded = load_diagram(FIGURE1)
    d = loaded.diagram
    names = [n for n, b in d.blocks.items() if n != "arm" and b.type_name != "recorder"]
    return export_group_fmu(d, names, path, version, "controller_side"), loaded.base_step


def _arm(version: str, path: Path) -> tuple[Path, float]:
    loaded = load_diagram(FIGURE1)
    return export_fmu(loaded.diagram, "arm", path, version), loaded.base_step


KINDS = {"pid": _pid, "controller_side": _controller_side, "arm": _arm}


@pytest.fixture(
    scope="module",
    params=[(k, v) for k in KINDS for v in ("2.0", "3.0")],
    ids=[f"{k}-fmi{v[0]}" for k in KINDS for v in ("2.0", "3.0")],
)
def exported(request, tmp_path_factory):
    """(FMU path, its communication step, its FMI version), exported once per module."""
    require_c_compiler()
    kind, version = request.param
    folder = tmp_path_factory.mktemp(f"{kind}{version[0]}")
    path, step = KINDS[kind](version, folder / f"{kind}.fmu")
    return path, step, version


def unzip(fmu: Path, where: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(where)
    return where


def listed_sources(root: Path) -> list[str]:
    build = ET.parse(root / "sources" / "buildDescription.xml").getroot()
    configs = build.findall("BuildConfiguration")
    assert len(configs) == 1
    file_sets = configs[0].findall("SourceFileSet")
    assert [s.get("language") for s in file_sets] == ["C99"]
    return [f.get("name") for f in file_sets[0].iter("SourceFile")]


def test_every_shipped_c_file_compiles_alone_without_warnings(exported, tmp_path):
    fmu, _, version = exported
    root = unzip(fmu, tmp_path / "fmu")
    sources = root / "sources"
    listed = listed_sources(root)
    assert sorted(listed) == sorted(p.name for p in sources.glob("*.c"))
    glue = "fmi3_glue.c" if version == "3.0" else "fmi2_glue.c"
    assert {glue, "diagram_model.c", "model_program.c"} <= set(listed)
    for name in listed:
        for flags in WARNINGS:
            done = subprocess.run(
                [compiler(), *flags, "-c", name, "-o", str(tmp_path / "out.o")],
                cwd=sources,
                capture_output=True,
                text=True,
                check=False,
            )
            assert done.returncode == 0 and not done.stderr, f"{name} {flags}:\n{done.stderr}"


def _require_cmake() -> None:
    if shutil.which("cmake") is None:
        reason = "no cmake on PATH: fmpy's build_platform_binary (fmpy compile) needs it"
        if os.environ.get(REQUIRE_ENV, "") not in ("", "0"):
            pytest.fail(f"{reason} ({REQUIRE_ENV} is set: this machine must have it)")
        pytest.skip(reason)


class RandomSource(Block):
    """Row round(t/dt) of ``values``: a new random value every hit, the same in every run."""

    traceable = False

    def __init__(self, values: np.ndarray, dt: float) -> None:
        self.values = values
        self.dt = dt
        super().__init__(outputs={"y": values.shape[1]}, feedthrough=False, sample_time=dt)

    def output(self, t, state, inputs):
        return (tuple(float(v) for v in self.values[round(t / self.dt)]),)


def run(fmu: FMUBlock, step: float) -> dict[str, np.ndarray]:
    """Every output of ``fmu`` over STEPS steps, its inputs random in [0.3, 1.2] (seeded).

    That range keeps the arm and the controller away from q2 = 0, where J⁻¹ does not exist.
    """
    rng = np.random.default_rng(11)
    d = Diagram("run")
    d.add("m", fmu)
    for port in fmu.input_ports:
        d.add(f"in_{port.name}", RandomSource(rng.uniform(0.3, 1.2, (STEPS + 1, port.width)), step))
        d.connect(f"in_{port.name}.y", f"m.{port.name}")
    d.record(*(f"m.{p.name}" for p in fmu.output_ports))
    results = Simulator(d, base_step=step).run(STEPS * step)
    return {p.name: results[f"m.{p.name}"] for p in fmu.output_ports}


#: The rebuild (CMake, a few seconds each) for one FMU of each FMI version, not all six.
REBUILT = [("controller_side", "2.0"), ("arm", "3.0")]


@pytest.mark.parametrize("exported", REBUILT, ids=[f"{k}-fmi{v[0]}" for k, v in REBUILT],
                         indirect=True)  # fmt: skip
def test_fmpy_rebuilds_the_binary_from_the_sources_and_it_runs_the_same(exported, tmp_path):
    _require_cmake()
    fmu, step, _ = exported
    root = unzip(fmu, tmp_path / "fmu")
    shipped = next((root / "binaries").rglob("*.so"))
    shutil.rmtree(root / "binaries")  # the rebuilt FMU has only what the sources give
    build = tmp_path / "build"
    build.mkdir()
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from fmpy.build import build_platform_binary as b; "
            "b(sys.argv[1], sys.argv[2], all_warnings=True, "
            "cmake_options={'CMAKE_COMPILE_WARNING_AS_ERROR:BOOL': 'ON'})",
            str(root),
            str(build),
        ],
        capture_output=True,
        text=True,
        check=False,
    )  # in a child process: CMake's output stays out of the test's
    assert done.returncode == 0, done.stdout + done.stderr
    assert "warning" not in done.stdout.lower() + done.stderr.lower(), done.stdout
    rebuilt_binary = root / shipped.relative_to(root)
    assert rebuilt_binary.is_file()  # where the FMI version's platform folder says
    rebuilt = tmp_path / f"rebuilt_{fmu.name}"
    create_zip_archive(rebuilt, root)
    a = run(FMUBlock(str(fmu), dt=step), step)
    # The rebuilt one in its own process: its library cannot be mistaken for the shipped one.
    b = run(FMUBlock(str(rebuilt), dt=step, isolate=True), step)
    assert a.keys() == b.keys() and a
    assert max(float(np.ptp(v)) for v in a.values()) > 0.0
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def test_python_m_fmpy_validate_exits_0(exported):
    fmu, _, _ = exported
    done = subprocess.run(
        [sys.executable, "-m", "fmpy", "validate", str(fmu)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
