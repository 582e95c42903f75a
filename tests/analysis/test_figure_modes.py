"""Figures are ordinary files: written with the mode the umask gives, as any program's are.

``blocks analyze --out`` wrote its PNGs through ``mkstemp``, mode 0600 whatever the umask
(a group could not read a shared analysis). Checked beside the other figures the
commands write: ``blocks run``'s plots and ``blocks show --svg``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from blocks.cli.main import main
from tests.analysis.test_cli import HAND_LOOP

UMASKS = (0o022, 0o027, 0o077)


@pytest.fixture(params=UMASKS, ids=[f"umask {m:03o}" for m in UMASKS])
def umask(request) -> Iterator[int]:
    before = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(before)


def modes(paths: list[Path]) -> set[int]:
    return {p.stat().st_mode & 0o777 for p in paths}


def test_analysis_figures_honour_the_umask(tmp_path, umask, capsys):
    diagram = tmp_path / "hand_loop.yaml"
    diagram.write_text(HAND_LOOP)
    out = tmp_path / "figs"
    assert main(["analyze", str(diagram), "plant", "--out", str(out)]) == 0
    assert main(["analyze", str(diagram), "--closed-loop", "--at", "0.3", "--out", str(out)]) == 0
    figures = sorted(out.glob("*.png"))
    assert len(figures) >= 4
    assert modes(figures) == {0o666 & ~umask}
    assert not list(out.glob(".*"))  # no temporary left beside them


def test_run_plots_and_show_drawings_honour_the_umask(tmp_path, umask, capsys):
    diagram = tmp_path / "hand_loop.yaml"
    diagram.write_text(HAND_LOOP + "record: [plant.y]\nplots:\n  - {signals: [plant.y]}\n")
    assert main(["run", str(diagram), "--out", str(tmp_path / "results")]) == 0
    assert main(["show", str(diagram), "--svg", str(tmp_path / "d.svg")]) == 0
    figures = [*sorted((tmp_path / "results").glob("*.png")), tmp_path / "d.svg"]
    assert len(figures) >= 2
    assert modes(figures) == {0o666 & ~umask}
