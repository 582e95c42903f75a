"""A results folder holds exactly one run, even when ``blocks run`` is killed while saving.

Each trial forks a process that runs ``blocks run`` (the command's ``main``,
with everything imported already, so a trial costs milliseconds, not the
second of a fresh interpreter) into a folder that holds an earlier run of
another diagram, and SIGKILLs it at a random moment of its save (which begins
with the run: the rows are streamed into the staging folder). Whatever the
moment, the folder must hold all the files of one of the two runs and nothing
of the other, in both layouts: results.npz and results.csv (a short run), and
the rows files of a long one.
"""

from __future__ import annotations

import json
import os
import random
import select
import shutil
import signal
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from blocks import Results
from blocks.cli.main import main
from blocks.engine import results_writing

DIAGRAM = """\
name: {name}
base_step: 0.001
duration: 0.5
parameters:
  c: {value}
blocks:
  source: {{type: constant, value: c}}
record: [source.y]
plots:
  - title: {name}
    file: {name}_plot
    signals: [source.y]
"""

TRIALS = 20


@pytest.fixture
def runs(tmp_path: Path) -> dict[str, Path]:
    """Two diagrams that differ in every file they produce (value, hash, plot name)."""
    paths = {}
    for name, value in (("old", 1.0), ("new", 2.0)):
        paths[name] = tmp_path / f"{name}.yaml"
        paths[name].write_text(DIAGRAM.format(name=name, value=value))
    return paths


#: The files of each layout besides the diagram's copy, metadata.json and the PNG.
LAYOUTS = {"npz": ["results.csv", "results.npz"], "rows": ["rows-0.npy", "time-0.npy"]}


@pytest.fixture(params=sorted(LAYOUTS))
def layout(request, monkeypatch) -> str:
    """Both layouts of a folder: a short run's results.npz and CSV, a long run's rows files."""
    if request.param == "rows":
        monkeypatch.setattr("blocks.engine.results.MAX_NPZ_BYTES", -1)
        monkeypatch.setattr(results_writing, "MAX_CSV_BYTES", -1)
    return request.param


def which_run(folder: Path, runs: dict[str, Path], layout: str) -> str:
    """The one run whose files the folder holds; fails if it holds a mix or misses a file."""
    names = sorted(os.listdir(folder))
    meta = json.loads((folder / "metadata.json").read_text())
    run = meta["diagram"]
    assert names == sorted(
        ["diagram.yaml", "metadata.json", *LAYOUTS[layout], f"{run}_plot.png"]
    ), names
    value = {"old": 1.0, "new": 2.0}[run]
    results = Results.load(folder)
    assert results.metadata["diagram"] == run
    assert len(results.t) == 501 and np.all(results["source.y"] == value)
    assert (folder / "diagram.yaml").read_bytes() == runs[run].read_bytes()
    if layout == "npz":
        last = (folder / "results.csv").read_text().splitlines()[-1]
        assert float(last.split(",")[1]) == value
    assert (folder / f"{run}_plot.png").read_bytes().startswith(b"\x89PNG")
    return run


def start(argv: list[str]) -> tuple[int, int]:
    """Fork a process running ``blocks`` with ``argv``; its pid and a pipe that says ``s``
    when the save starts and ``e`` when it has ended."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never return into pytest
        code = 70
        try:
            os.close(read_end)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            _announce_saves(write_end)
            code = main(argv)
        finally:
            os._exit(code)
    os.close(write_end)
    return pid, read_end


def _announce_saves(fd: int) -> None:
    from blocks.engine import results

    original = results.replacing

    @contextmanager
    def announced(folder, *args, **options):
        os.write(fd, b"s")
        with original(folder, *args, **options) as staging:
            yield staging
        os.write(fd, b"e")

    results.replacing = announced


def wait_for(fd: int, marker: bytes, timeout: float = 300.0) -> None:
    """Read ``marker`` from the child (the timeout only keeps a broken child from hanging)."""
    ready, _, _ = select.select([fd], [], [], timeout)
    assert ready, f"no {marker!r} from the child within {timeout} s"
    assert os.read(fd, 1) == marker


@pytest.mark.parametrize("swap", ["exchange", "aside"])
def test_a_killed_save_leaves_one_whole_run(runs, tmp_path, monkeypatch, swap, layout):
    """With renameat2's exchange the folder is always whole; without it (old aside, new in)
    a kill between the two renames leaves the old run aside, which the next save (or
    :func:`recover`) puts back."""
    from blocks.engine import results, results_folder

    if swap == "aside":
        monkeypatch.setattr(results_folder, "_exchange", lambda a, b: False)
    out = tmp_path / "results"
    argv = ["run", str(runs["new"]), "--out", str(out)]
    assert main(["run", str(runs["old"]), "--out", str(out)]) == 0
    assert which_run(out, runs, layout) == "old"
    old = tmp_path / ".old-run-copy"
    shutil.copytree(out, old)

    # How long a run and its save take here: the kills fall within, and a little after (this
    # only spreads the kills; nothing is bounded by it).
    pid, fd = start(argv)
    wait_for(fd, b"s")
    began = time.perf_counter()
    wait_for(fd, b"e")
    save_time = time.perf_counter() - began
    assert os.waitpid(pid, 0)[1] == 0
    assert which_run(out, runs, layout) == "new"

    rng = random.Random(20261215)
    seen = {"old": 0, "new": 0}
    leftovers = missing = 0
    for trial in range(TRIALS if swap == "exchange" else TRIALS // 2):
        if trial % 2 == 0:  # start half the trials from the old run again
            shutil.rmtree(out)
            shutil.copytree(old, out)
        pid, fd = start(argv)
        wait_for(fd, b"s")
        time.sleep(rng.uniform(0, 1.2 * save_time))
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        os.close(fd)
        if not out.exists():
            assert swap == "aside", "with an exchange the folder is never missing"
            missing += 1
            results.recover(out)
        seen[which_run(out, runs, layout)] += 1
        leftovers += any(".saving-" in p.name for p in tmp_path.iterdir())

    # The next save sweeps what the killed ones left beside the folder.
    shutil.rmtree(old)
    assert main([*argv, "--no-plots"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.yaml", "old.yaml", "results"]
    assert leftovers > 0, "no kill landed during a save: the test proved nothing"
    print(
        f"{swap}: save {save_time * 1000:.0f} ms; after the kills: {seen}; "
        f"staging left {leftovers}x; folder put back {missing}x"
    )


@pytest.mark.parametrize("swap", ["exchange", "aside"])
def test_runs_at_the_same_time_leave_one_whole_run(runs, tmp_path, monkeypatch, swap, layout):
    """Four runs of two diagrams into one folder at once, twice: one whole run remains.

    Both ways of swapping: renameat2's exchange, and (where a file system has
    none) the old folder renamed aside and the new one in.
    """
    if swap == "aside":
        from blocks.engine import results_folder

        monkeypatch.setattr(results_folder, "_exchange", lambda a, b: False)
    out = tmp_path / "results"
    assert main(["run", str(runs["old"]), "--out", str(out)]) == 0
    for _ in range(2):
        children = [
            start(["run", str(runs[name]), "--out", str(out)])
            for name in ("old", "new", "old", "new")
        ]
        for pid, fd in children:
            assert os.waitpid(pid, 0)[1] == 0
            os.close(fd)
        which_run(out, runs, layout)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["new.yaml", "old.yaml", "results"]
