"""``blocks run`` with a native FMU that hangs or dies: the run stops cleanly and keeps its rows.

The counter FMU (isolated, the default) hangs or crashes in the step from
t = 0.05 s (tick 5). Before it hangs it writes its process id into the file
``BLOCKS_TEST_HANGING`` names, so the test sends its signal only once the hang has
begun. Each row records the FMU's ``steps`` output, the number of steps it had
completed: the rows kept are exactly the ticks done before the hang.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from blocks import Results

from .conftest import counter_diagram

#: Seconds a test waits for the run before it calls it broken: a guard against a test
#: that would hang for ever, not a measure (the machine may be loaded).
GUARD = 300.0


def start_run(folder: Path, fmu: Path, misbehave: int) -> tuple[subprocess.Popen, Path, Path]:
    """``blocks run`` of the counter misbehaving so, in ``folder``; its private temp folder."""
    path = folder / "counting.yaml"
    starts = f"{{misbehave: {misbehave}, misbehave_at: 0.05}}"
    path.write_text(counter_diagram(fmu, duration=1000.0, start_values=starts))
    scratch = folder / "tmpdir"
    scratch.mkdir()
    hanging = folder / "hanging"
    env = dict(os.environ, TMPDIR=str(scratch), BLOCKS_TEST_HANGING=str(hanging))
    proc = subprocess.Popen(
        [sys.executable, "-m", "blocks", "run", str(path), "--out", "out", "--no-plots"],
        cwd=folder,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, hanging, scratch


def wait_for(path: Path, proc: subprocess.Popen) -> int:
    """The process id written into ``path`` once it exists (the run goes on meanwhile)."""
    deadline = time.monotonic() + GUARD
    while not (path.exists() and path.read_text().endswith("\n")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the FMU never began to hang"
        time.sleep(0.02)
    return int(path.read_text())


def is_running(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (an orphan's may wait to be reaped)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.parametrize(
    ("signum", "code", "said"),
    [(signal.SIGTERM, 143, "interrupted by SIGTERM"), (signal.SIGINT, 130, "interrupted")],
    ids=["SIGTERM", "SIGINT"],
)
def test_a_signal_stops_a_hung_fmu_and_keeps_the_rows(counter_fmu, tmp_path, signum, code, said):
    proc, hanging, scratch = start_run(tmp_path, counter_fmu, misbehave=3)
    try:
        child = wait_for(hanging, proc)
        assert child != proc.pid  # the FMU hangs in the child, not in `blocks run`
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=GUARD)
    finally:
        proc.kill()
    assert proc.returncode == code, err
    assert "Traceback" not in err
    assert f"counting: {said}, 0.05 s simulated in " in out
    results = Results.load(tmp_path / "out")
    assert results.status == "interrupted"
    assert list(results["counter.steps"][:, 0]) == [0, 1, 2, 3, 4, 5]  # tick 5 hung in update
    assert list(results.t) == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    assert not is_running(child)
    assert list(scratch.iterdir()) == []  # the killed child's unpacked folder is gone


def test_an_fmu_that_exits_in_a_step_is_a_failed_run_with_its_rows(counter_fmu, tmp_path):
    """In-process, ``_exit(0)`` ended ``blocks run`` with status 0 and nothing saved."""
    proc, _, scratch = start_run(tmp_path, counter_fmu, misbehave=2)
    try:
        _, err = proc.communicate(timeout=GUARD)
    finally:
        proc.kill()
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    assert (
        "blocks run: t = 0.05 s (tick 5): block 'counter' failed in update(): FMUCrashError: "
        "FMU counter.fmu: the FMU's process (isolated) exited with status 0 in update() at "
        "t = 0.05 s" in err
    )
    assert "the results up to the failure (6 rows) are in out/" in err
    results = Results.load(tmp_path / "out")
    assert results.status == "failed"
    assert list(results["counter.steps"][:, 0]) == [0, 1, 2, 3, 4, 5]
    assert list(scratch.iterdir()) == []


def test_the_child_does_not_outlive_a_killed_parent(counter_fmu, tmp_path):
    """SIGKILL cannot be handled: the child sees its parent's end of the socket close."""
    proc, hanging, scratch = start_run(tmp_path, counter_fmu, misbehave=3)
    try:
        child = wait_for(hanging, proc)
        proc.kill()
        proc.communicate(timeout=GUARD)
        deadline = time.monotonic() + GUARD
        while is_running(child):
            assert time.monotonic() < deadline, "the child outlived its parent"
            time.sleep(0.02)
    finally:
        proc.kill()
        if is_running(child):
            os.kill(child, signal.SIGKILL)
    assert list(scratch.iterdir()) == []  # the child removed its unpacked folder as it went
