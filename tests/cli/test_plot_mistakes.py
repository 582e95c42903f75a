"""``blocks plot`` on folders that are not (whole) results: one plain line, exit 2."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main

PID = Path(__file__).resolve().parents[2] / "diagrams" / "pid_multirate.yaml"


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("pid") / "results"
    assert main(["run", str(PID), "--out", str(folder), "--duration", "0.2", "--no-plots"]) == 0
    return folder


def plot(capsys, *argv) -> tuple[int, str]:
    code = main(["plot", *map(str, argv)])
    return code, capsys.readouterr().err


def broken(results: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "copy"
    shutil.copytree(results, folder)
    return folder


def test_the_results_redraw(results, capsys, tmp_path):
    code, err = plot(capsys, results, "--out", tmp_path / "png")
    assert code == 0, err
    assert (tmp_path / "png" / "step_response.png").is_file()


def test_an_archive_that_is_not_ours(results, capsys, tmp_path):
    folder = broken(results, tmp_path)
    (folder / "results.npz").write_bytes(b"not a zip")
    assert plot(capsys, folder) == (
        2,
        f"blocks plot: error: {folder}/results.npz is not a results file of `blocks run`\n",
    )
    np.savez(folder / "results.npz", something=np.zeros(3))
    assert plot(capsys, folder)[0] == 2


def test_a_pickle_is_not_offered_to_be_loaded(results, capsys, tmp_path):
    folder = broken(results, tmp_path)
    np.save(folder / "results.npz.npy", np.array([object()], dtype=object))
    (folder / "results.npz.npy").rename(folder / "results.npz")
    code, err = plot(capsys, folder)
    assert code == 2
    assert "allow_pickle" not in err and "trust" not in err


def test_missing_or_broken_metadata(results, capsys, tmp_path):
    folder = broken(results, tmp_path)
    (folder / "metadata.json").unlink()
    assert plot(capsys, folder) == (
        2,
        f"blocks plot: error: {folder} holds no metadata.json, where the plot spec is kept: "
        "give a folder written by `blocks run`\n",
    )
    (folder / "metadata.json").write_text("{bad")
    code, err = plot(capsys, folder)
    assert code == 2
    assert err.startswith(f"blocks plot: error: {folder}/metadata.json is not valid JSON (")


def test_out_pointing_at_a_file(results, capsys, tmp_path):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    assert plot(capsys, results, "--out", a_file) == (
        2,
        f"blocks plot: error: --out {a_file}: it is a file, not a folder\n",
    )
