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


def _export_arm_fmu(folder: Path) -> Path:
    """figure1_fmu.yaml runs the arm as an FMU exported from figure1.yaml (see its comment):
    the README's layout, ``diagrams/figure1_fmu.yaml`` naming ``../build/arm.fmu``."""
    (folder / "diagrams").mkdir()
    copy = folder / "diagrams" / "figure1_fmu.yaml"
    shutil.copy(DIAGRAMS[0].parent / "figure1_fmu.yaml", copy)
    code = main(
        [
            "fmu",
            "export",
            str(DIAGRAMS[0].parent / "figure1.yaml"),
            "arm",
            "-o",
            str(folder / "build" / "arm.fmu"),
        ]
    )
    assert code == 0
    return copy


#: Diagrams that need an artefact built first; they return the diagram to run.
PREPARE = {"figure1_fmu.yaml": _export_arm_fmu}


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
