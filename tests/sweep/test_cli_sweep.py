"""``blocks sweep`` end to end: a local cluster, a scheduler with a worker killed, a stopped client.

Every sweep here is 64 members of a small saturated lag (its gain k over
1–50) for 1 s, in 16 chunks of 4, on the interpreted engine (no compile:
compile time is not the point), and is compared with the same 64 members
computed in this process as one members run. The clusters are real: ``dask
scheduler`` and two ``dask worker`` processes on 127.0.0.1, or the local
cluster that ``blocks sweep`` starts; the clients are real ``blocks sweep``
processes, stopped by SIGINT (as Ctrl-C in a terminal: the whole process
group) and SIGKILL, then resumed (with the command they print).
"""

from __future__ import annotations

import io
import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.cli.sweep import MembersBar
from blocks.sweep import distributed
from tests.sweep.helpers import lag
from tests.sweep.test_distributed import dask_cluster, wait_until

pytestmark = pytest.mark.slow

LAG = lag(
    0.001,
    0.5,
    """\
sweep:
  metrics:
    final: final(state.y[0])
    rise: first_time(state.y[0] >= 0.5)
    effort: rms(limit.y[0])
""",
)
MEMBERS = 64
SWEPT = f"k={{linspace: [1, 50, {MEMBERS}]}}"
BLOCKS = str(Path(sys.executable).parent / "blocks")
TIMEOUT = 60


@pytest.fixture(scope="module")
def diagram(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("diagram") / "lag.yaml"
    path.write_text(LAG)
    return str(path)


@pytest.fixture(scope="module")
def args(diagram) -> list[str]:
    return [diagram, "--set", SWEPT, "--chunk", "4", "--duration", "1", "--engine", "interpreted"]


def sweep_plan(diagram: str, chunk: int = 4):
    from blocks.sweep.plan import plan_sweep

    return plan_sweep(diagram, sets=[SWEPT], chunk=chunk, duration=1.0, engine="interpreted")


@pytest.fixture(scope="module")
def reference(diagram):
    """The 64 members computed here, as one members run (one chunk of 64)."""
    from blocks.sweep.chunk import run_chunk

    plan = sweep_plan(diagram, chunk=MEMBERS)
    assert len(plan.tasks) == 1
    result = run_chunk(plan.tasks[0])
    assert result.runs == 1 and not any(result.errors)
    return result


# --- mistakes of the user: one line, exit 2 -------------------------------------------------


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["sweep", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_line(err: str) -> bool:
    return len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_missing_diagram_is_one_line(capsys, tmp_path):
    code, _, err = run_cli(capsys, str(tmp_path / "nothere.yaml"), "--out", str(tmp_path / "o"))
    assert code == 2 and one_line(err) and "nothere.yaml" in err


def test_a_bad_sweep_value_is_one_located_line(capsys, tmp_path, diagram):
    code, _, err = run_cli(capsys, diagram, "--set", "k={linspace: [1, 5]}", "--out", "o")
    assert code == 2 and one_line(err)
    assert err.startswith("--set k={linspace: [1, 5]}: ") and "linspace" in err
    code, _, err = run_cli(capsys, diagram, "--set", "kk={linspace: [1, 5, 3]}", "--out", "o")
    assert code == 2 and one_line(err) and "kk" in err
    assert not Path("o").exists()


def test_an_out_that_holds_a_sweep_needs_resume_or_another_folder(capsys, tmp_path, args):
    from blocks.sweep.plan import plan_sweep
    from blocks.sweep.store import SweepStore

    other, same = tmp_path / "other", tmp_path / "same"
    SweepStore.create(other, plan_sweep(args[0], sets=["u_max={linspace: [1, 2, 3]}"]))
    SweepStore.create(same, sweep_plan(args[0]))
    for resume in ([], ["--resume"]):
        code, _, err = run_cli(capsys, *args, "--out", str(other), *resume)
        assert code == 2 and one_line(err)
        assert err.startswith(f"blocks sweep: error: --out {other}: {other} holds another sweep")
    code, _, err = run_cli(capsys, *args, "--out", str(same))
    assert code == 2 and one_line(err)
    assert f"holds this sweep already (0 of {MEMBERS} members done): add --resume" in err


def test_a_scheduler_that_cannot_be_reached_is_one_line(capsys, tmp_path, args):
    import dask
    import distributed  # noqa: F401 - its config defaults must be there before dask.config.set

    # (dask.config.set of a key under a section that is not there yet removes the whole
    # section on exit, the defaults distributed adds on import with it)
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        argv = [*args, "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "o")]
        code, _, err = run_cli(capsys, *argv)
    assert code == 2 and one_line(err)
    assert err.startswith("blocks sweep: error: --scheduler tcp://127.0.0.1:9: cannot reach the")


@pytest.mark.parametrize(
    ("options", "said"),
    [
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "give one or the other"),
        (["--workers", "0"], "--workers 0: give a whole number"),
        (["--chunk", "0"], "--chunk 0: give a whole number"),
        (["--duration", "-1"], "--duration -1: give a positive number"),
    ],
)
def test_options_out_of_range_are_one_line(capsys, tmp_path, diagram, options, said):
    code, _, err = run_cli(capsys, diagram, *options, "--out", str(tmp_path / "o"))
    assert code == 2 and said in err and one_line(err)


# --- the progress bar --------------------------------------------------------------------


def test_the_bar_counts_members_with_throughput_and_time_left():
    now = [0.0]
    stream = io.StringIO()
    bar = MembersBar(stream=stream, clock=lambda: now[0], delay=0.0)
    bar(40, 100)  # 40 written by an earlier run: not in the throughput
    for k in (45, 55, 65, 100):
        now[0] += 1.0
        bar(k, 100)
    lines = stream.getvalue().splitlines()
    assert lines[0].endswith("40 of 100 members, 0 members/s, time left unknown")
    assert lines[1].endswith("55 of 100 members, 7.5 members/s, 6 s to go")  # 15 in 2 s
    assert lines[-1].endswith("100 of 100 members, 15 members/s, 0 s to go")
    assert lines[-1].startswith("[" + "#" * 30 + "] 100%")


# --- real sweeps -------------------------------------------------------------------------


def stored(out: Path):
    from blocks.sweep.store import SweepStore

    return SweepStore.open(out).dataset()


def assert_equals_reference(out: Path, reference) -> None:
    ds = stored(out)
    assert ds["done"].values.all() and not ds["error"].values.any()
    for name, values in reference.metrics.items():
        assert np.array_equal(ds[name].values, values, equal_nan=True), name


def chunks_written(out: Path) -> int:
    from blocks.sweep.store import SweepStore, SweepStoreError

    try:
        return len(SweepStore.open(out).done())
    except (SweepStoreError, OSError):  # not made yet
        return 0


def start_sweep(*argv: str, cwd: Path) -> subprocess.Popen:
    """``blocks sweep`` in a process group of its own (a terminal's Ctrl-C reaches all of it)."""
    return subprocess.Popen(
        [BLOCKS, "sweep", *argv],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def finish(process: subprocess.Popen) -> tuple[int, str, str]:
    try:
        out, err = process.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        out, err = process.communicate(timeout=10)
        pytest.fail(f"blocks sweep ran past {TIMEOUT} s:\n{err}")
    return process.returncode, out, err


@pytest.fixture
def cluster(tmp_path):
    with dask_cluster(tmp_path) as running:
        yield running


def test_a_sweep_on_the_local_cluster_equals_one_members_run(capsys, tmp_path, args, reference):
    out = tmp_path / "o"
    code, stdout, _ = run_cli(capsys, *args, "--workers", "2", "--out", str(out))
    assert code == 0
    assert f"{MEMBERS} of {MEMBERS} members done, 0 failed, {MEMBERS} computed in " in stdout
    assert "members/s on 2 workers); results in " in stdout and f"{out}/ (Zarr)" in stdout
    assert_equals_reference(out, reference)


def test_a_metric_that_keeps_its_signals_is_noted_and_the_plan_says_each_path(
    capsys, tmp_path, args
):
    import json

    out = tmp_path / "o"
    settle = "settle=settling_time(state.y[0], 0, 1, 0.05)"
    code, _, err = run_cli(capsys, *args, "--metric", settle, "--workers", "1", "--out", str(out))
    assert code == 0
    assert (
        "blocks sweep: note: each chunk keeps every row of the signals these metrics read, to "
        "reduce them at its end: settle (settling_time() looks for the last row outside the "
        "band around the window's final value)"
    ) in err
    paths = json.loads((out / "plan.json").read_text())["metric_paths"]
    assert paths == {"final": "online", "rise": "online", "effort": "online"} | {
        "settle": "stored: settling_time() looks for the last row outside the band around the "
        "window's final value"
    }


def test_a_worker_killed_in_the_middle_of_a_sweep_loses_no_member(
    cluster, tmp_path, args, reference
):
    out = tmp_path / "o"
    process = start_sweep(*args, "--scheduler", cluster.address, "--out", str(out), cwd=tmp_path)
    try:
        wait_until(lambda: chunks_written(out) >= 1, TIMEOUT, "the first chunk")
        cluster.kill_a_busy_worker(timeout=TIMEOUT)
        assert chunks_written(out) < MEMBERS // 4, "the sweep was over before the kill"
    finally:
        code, stdout, err = finish(process)
    assert code == 0, err
    assert f"{MEMBERS} of {MEMBERS} members done, 0 failed" in stdout
    assert len(cluster.worker_pids()) == 1
    assert_equals_reference(out, reference)


def resume_argv(err: str) -> list[str]:
    """The command ``blocks sweep`` said to resume with, without its ``blocks sweep``."""
    line = next(x for x in err.splitlines() if "resume with: " in x)
    words = shlex.split(line.partition("resume with: ")[2])
    assert words[:2] == ["blocks", "sweep"] and words[-1] == "--resume"
    return words[2:]


def test_a_sweep_stopped_by_ctrl_c_resumes_to_the_same_results(capsys, tmp_path, args, reference):
    out = tmp_path / "o"
    process = start_sweep(*args, "--workers", "1", "--out", str(out), cwd=tmp_path)
    try:
        wait_until(lambda: chunks_written(out) >= 1, TIMEOUT, "the first chunk")
        os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the client and workers
    finally:
        code, _, err = finish(process)
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    written = chunks_written(out)
    assert 1 <= written < MEMBERS // 4, "the sweep was not stopped in the middle"
    assert f"stopped by SIGINT: {MEMBERS - 4 * written} members not computed" in err
    code, stdout, _ = run_cli(capsys, *resume_argv(err))
    assert code == 0
    assert f"members done, 0 failed, {MEMBERS - 4 * written} computed in" in stdout
    assert_equals_reference(out, reference)


def test_a_sweep_whose_client_is_killed_resumes_to_the_same_results(
    cluster, capsys, tmp_path, args, reference, monkeypatch
):
    out = tmp_path / "o"
    process = start_sweep(*args, "--scheduler", cluster.address, "--out", str(out), cwd=tmp_path)
    try:
        wait_until(lambda: chunks_written(out) >= 1, TIMEOUT, "the first chunk")
        os.kill(process.pid, signal.SIGKILL)
    finally:
        code, _, _ = finish(process)
    assert code == -signal.SIGKILL
    written = chunks_written(out)
    assert written < MEMBERS // 4, "the sweep was not stopped in the middle"
    argv = [*args, "--scheduler", cluster.address, "--out", str(out), "--resume"]
    code, stdout, _ = run_cli(capsys, *argv)
    assert code == 0
    assert f"members done, 0 failed, {MEMBERS - 4 * written} computed in" in stdout
    assert_equals_reference(out, reference)
    connections = []  # a finished sweep computes nothing: it connects to no cluster
    monkeypatch.setattr(distributed, "_connect", lambda *a: connections.append(a))
    code, stdout, _ = run_cli(capsys, *argv)
    assert code == 0 and f"{MEMBERS} of {MEMBERS} members done, 0 failed, 0 computed;" in stdout
    assert connections == []
