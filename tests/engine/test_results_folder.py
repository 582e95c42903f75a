"""A results folder holds one run: a save swaps a whole new folder in, or leaves the old one."""

from __future__ import annotations

import errno
import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from blocks import Diagram, Results, Simulator
from blocks.engine import results_folder
from blocks.engine.results import ResultsFolderError, check_replaceable, replacing
from blocks.library import Constant


def run_of(value: float, duration: float = 0.1) -> Results:
    d = Diagram(f"constant_{value:g}")
    d.add("c", Constant(value))
    d.record("c.y")
    return Simulator(d, base_step=0.01).run(duration)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def siblings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.parent.iterdir() if p.name != folder.name)


@pytest.fixture(params=["exchange", "aside"])
def swap(request, monkeypatch) -> str:
    """Both ways of swapping: one renameat2 exchange, or old aside and new in."""
    if request.param == "aside":
        monkeypatch.setattr(results_folder, "_exchange", lambda a, b: False)
    return request.param


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    out = tmp_path / "parent" / "results"
    out.parent.mkdir()
    return out


def test_a_save_replaces_every_file_of_the_run_before(folder, swap):
    run_of(1.0).save(folder)
    (folder / "old_plot.png").write_bytes(b"png of an earlier diagram")
    run_of(2.0).save(folder)
    assert sorted(os.listdir(folder)) == ["metadata.json", "results.csv", "results.npz"]
    assert Results.load(folder)["c.y"][0, 0] == 2.0
    assert siblings(folder) == []


def test_a_failed_save_leaves_the_old_run_whole_and_nothing_beside_it(folder, swap, monkeypatch):
    run_of(1.0).save(folder)
    before = snapshot(folder)

    def disk_full(*args):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("blocks.engine.results.write_csv", disk_full)
    with pytest.raises(OSError, match="No space"):
        run_of(2.0).save(folder)
    assert snapshot(folder) == before
    assert siblings(folder) == []


def test_an_interrupted_save_leaves_the_old_run_whole(folder, swap, monkeypatch):
    run_of(1.0).save(folder)
    before = snapshot(folder)

    def interrupted(self, staging):
        (staging / "results.npz").write_bytes(b"half")
        raise KeyboardInterrupt

    monkeypatch.setattr(Results, "write_into", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_of(2.0).save(folder)
    assert snapshot(folder) == before
    assert siblings(folder) == []


def test_the_last_save_to_finish_wins_whole(folder, swap, monkeypatch):
    """A slow save that started first and finishes last replaces a quick one that came between."""
    run_of(0.0).save(folder)
    quick_done = threading.Event()
    original = Results.write_into

    def write_into(self, staging):
        paths = original(self, staging)
        if self.signals["c.y"][0, 0] == 1.0:  # the slow one waits for the quick one
            assert quick_done.wait(5)
        return paths

    monkeypatch.setattr(Results, "write_into", write_into)
    slow = threading.Thread(target=run_of(1.0).save, args=(folder,))
    slow.start()
    time.sleep(0.05)
    run_of(2.0).save(folder)
    assert Results.load(folder)["c.y"][0, 0] == 2.0
    quick_done.set()
    slow.join(5)
    back = Results.load(folder)
    assert back["c.y"][0, 0] == 1.0
    assert back.metadata["diagram"] == "constant_1"
    assert siblings(folder) == []


def test_a_killed_save_is_swept_by_the_next_one(folder):
    run_of(1.0).save(folder)
    dead = folder.parent / ".results.saving-dead1234"
    dead.mkdir()
    (dead / "results.npz").write_bytes(b"half")
    aside = folder.parent / ".results.old-dead1234"
    aside.mkdir()
    unrelated = folder.parent / ".other.saving-x"
    unrelated.mkdir()
    run_of(2.0).save(folder)
    assert siblings(folder) == [".other.saving-x"]


def test_a_folder_holding_other_files_is_refused_not_replaced(folder):
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    with pytest.raises(ResultsFolderError, match="holds 'notes.txt', which is not a file of a run"):
        run_of(1.0).save(folder)
    assert (folder / "notes.txt").read_text() == "mine"
    (folder / "notes.txt").unlink()
    (folder / "sub").mkdir()
    with pytest.raises(ResultsFolderError, match="holds 'sub'"):
        run_of(1.0).save(folder)


def test_the_current_folder_is_refused(folder, monkeypatch):
    folder.mkdir()
    monkeypatch.chdir(folder)
    with pytest.raises(ResultsFolderError, match="is the current folder"):
        check_replaceable(".")
    with pytest.raises(ResultsFolderError, match="is the current folder"):
        check_replaceable(folder.parent)


def test_a_symlinked_folder_keeps_its_link(folder):
    run_of(1.0).save(folder)
    link = folder.parent / "latest"
    link.symlink_to(folder)
    run_of(2.0).save(link)
    assert link.is_symlink()
    assert Results.load(folder)["c.y"][0, 0] == 2.0


def test_the_folder_keeps_its_permissions(folder):
    run_of(1.0).save(folder)
    folder.chmod(0o750)
    run_of(2.0).save(folder)
    assert folder.stat().st_mode & 0o777 == 0o750


def test_a_staging_folder_is_private_until_swapped_in(folder):
    with replacing(folder) as staging:
        assert staging.parent == folder.parent
        assert staging.name.startswith(".results.saving-")
        np.save(staging / "x.npy", np.zeros(1))
        assert not folder.exists()
    assert sorted(os.listdir(folder)) == ["x.npy"]


def test_missing_parent_folders_are_made(tmp_path):
    out = tmp_path / "a" / "b" / "results"
    paths = run_of(1.0).save(out)
    assert paths["npz"] == out / "results.npz" and paths["npz"].is_file()


def test_a_save_killed_between_its_two_renames_is_put_back(folder):
    """Without an exchange, a kill between "old aside" and "new in" leaves no folder."""
    from blocks.engine.results import recover

    run_of(1.0).save(folder)
    aside = folder.parent / ".results.old-killed"
    folder.rename(aside)
    staging = folder.parent / ".results.saving-killed"
    staging.mkdir()
    recover(folder)
    assert Results.load(folder)["c.y"][0, 0] == 1.0
    assert siblings(folder) == []

    folder.rename(aside)  # and the next save does the same before its own swap
    run_of(2.0).save(folder)
    assert Results.load(folder)["c.y"][0, 0] == 2.0
    assert siblings(folder) == []
