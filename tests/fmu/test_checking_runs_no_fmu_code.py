"""Checking, drawing or compiling a diagram with an FMU never loads the FMU's binary.

The counter FMU's library has a constructor that, when ``BLOCKS_TEST_LOADED`` names a
file, appends a line to it: loading the library is running the FMU's code. Making the
block reads the archive only; the binary is loaded when a run starts.
"""

from __future__ import annotations

import os

import pytest

from blocks.cli.main import main
from blocks.engine import Simulator
from fmu.block import FMUBlock
from fmu.errors import FMUFileError

from .conftest import build_c_fmu, counter_diagram


@pytest.fixture
def tattle(tmp_path, monkeypatch):
    """The file the counter's library constructor writes to when it is loaded."""
    marker = tmp_path / "loaded.txt"
    monkeypatch.setenv("BLOCKS_TEST_LOADED", str(marker))
    return marker


def test_check_and_show_do_not_load_the_binary_and_run_does(counter_fmu, tattle, tmp_path):
    diagram = tmp_path / "counting.yaml"
    diagram.write_text(counter_diagram(counter_fmu, duration=0.05))
    assert main(["check", str(diagram)]) == 0
    assert main(["show", str(diagram), "--svg", str(tmp_path / "counting.svg")]) == 0
    assert not tattle.exists()
    assert main(["run", str(diagram), "--out", str(tmp_path / "out"), "--no-plots"]) == 0
    (line,) = tattle.read_text().splitlines()  # loaded once, by the isolated FMU's process
    assert line.startswith("loaded by pid ") and line != f"loaded by pid {os.getpid()}"


def test_making_and_compiling_the_block_loads_nothing_prepare_does(counter_fmu, tattle):
    block = FMUBlock(str(counter_fmu), dt=0.01, inputs=[])
    from blocks.engine import Diagram

    d = Diagram()
    d.add("counter", block)
    d.record("counter.steps")
    Simulator(d)
    assert not tattle.exists()
    block.prepare()
    assert tattle.exists()
    block.close()


def test_a_missing_binary_is_named_without_loading_anything(tmp_path):
    bad = build_c_fmu("counter", "linux64", tmp_path / "nobinary.fmu", binary=False)
    with pytest.raises(FMUFileError, match=r"binaries/linux64/counter\.so is not in the archive"):
        FMUBlock(str(bad), dt=0.01)


def test_a_binary_that_does_not_load_passes_the_check_and_fails_the_run(counter_fmu, tmp_path):
    """What only loading can tell: the check accepts it, the run names the failure."""
    import zipfile

    from blocks.engine import Diagram
    from blocks.errors import SimulationError

    broken = tmp_path / "garbage.fmu"
    with zipfile.ZipFile(counter_fmu) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            dst.writestr(item, b"not a shared library" if item.filename.endswith(".so") else data)
    block = FMUBlock(str(broken), dt=0.01, inputs=[])
    cwd = os.getcwd()
    d = Diagram()
    d.add("counter", block)
    d.record("counter.steps")
    with pytest.raises(
        SimulationError,
        match=r"block 'counter' failed in output\(\).*"
        r"garbage.fmu: cannot load its binary",
    ):
        Simulator(d).run(0.1)
    assert os.getcwd() == cwd  # FMPy's failed load leaves the binary's folder as the cwd
    block.close()
