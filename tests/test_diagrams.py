"""Every diagram shipped in diagrams/ passes `blocks check` and runs (for a few hundred ticks)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram
from blocks.engine.simulator import Simulator

DIAGRAMS = sorted((Path(__file__).resolve().parents[1] / "diagrams").glob("*.yaml"))

#: Ticks each diagram runs in this test (the full runs are the figure tests' business).
TICKS = 200


def test_there_are_diagrams():
    assert any(p.name == "pid_multirate.yaml" for p in DIAGRAMS)


def _with_fmus(name: str, *exports: list[str]):
    """A preparation for diagram ``name``, which runs FMUs exported from figure1.yaml (see its
    comment): the README's layout, ``diagrams/NAME`` naming ``../build/*.fmu``. Each export is
    the ``blocks fmu export`` arguments after the diagram file."""

    def prepare(folder: Path) -> Path:
        from tests.fmu.native_tools import require_c_compiler

        require_c_compiler()  # where none is, the test skips saying so
        (folder / "diagrams").mkdir()
        copy = folder / "diagrams" / name
        shutil.copy(DIAGRAMS[0].parent / name, copy)
        for arguments in exports:
            source = str(DIAGRAMS[0].parent / "figure1.yaml")
            assert main(["fmu", "export", source, *arguments]) == 0
        return copy

    return prepare


#: Diagrams that need an artefact built first; they return the diagram to run.
PREPARE = {
    "figure1_fmu.yaml": _with_fmus("figure1_fmu.yaml", ["arm", "-o", "build/arm.fmu"]),
    "figure1_two_fmus.yaml": _with_fmus(
        "figure1_two_fmus.yaml",
        ["arm", "-o", "build/arm.fmu"],
        ["--without", "arm", "--name", "controller_side", "-o", "build/controller_side.fmu"],
    ),
}


@pytest.mark.parametrize("path", DIAGRAMS, ids=lambda p: p.name)
def test_diagram_checks_and_runs(path, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if path.name in PREPARE:
        path = PREPARE[path.name](tmp_path)
    assert main(["check", str(path)]) == 0, capsys.readouterr().err
    probe = load_diagram(path)
    step = Simulator(probe.diagram, base_step=probe.base_step).base_step
    duration = min(probe.duration or np.inf, TICKS * step)
    loaded = load_diagram(path, duration=duration)
    results = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    assert results.status == "completed"
    assert results.t[-1] == pytest.approx(duration)
    assert set(results.signals) == set(loaded.recorded)
    for name, values in results.signals.items():
        assert np.all(np.isfinite(values)), name


#: The subsystem files shipped beside the diagrams (not run on their own: they are included).
COMPONENTS = sorted((DIAGRAMS[0].parent / "components").glob("*.yaml"))


def test_the_top_level_glob_holds_no_component():
    assert COMPONENTS and not set(COMPONENTS) & set(DIAGRAMS)


@pytest.mark.parametrize("path", COMPONENTS, ids=lambda p: p.name)
def test_every_component_loads_and_a_shipped_diagram_runs_it(path):
    from blocks.diagram_file import load_subsystem

    subsystem = load_subsystem(path)
    assert subsystem.input_ports and subsystem.output_ports
    users = [d for d in DIAGRAMS if f"components/{path.name}" in d.read_text()]
    assert users, f"no shipped diagram includes components/{path.name}"
    for user in users:  # each of them runs in test_diagram_checks_and_runs
        assert path.resolve() in {Path(f) for f in load_diagram(user).files}
