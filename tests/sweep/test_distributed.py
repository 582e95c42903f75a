"""run_sweep on real Dask clusters: a local one, and a scheduler and two workers started here.

The chunks here are a stand-in for a members run (a chunk's "members" are
numbers, its metric their squares, member 5 a member fault), so that these
tests are about the distribution: every chunk written exactly once, a worker
killed in the middle, a chunk that raises, a client stopped and resumed. The
stand-in's module is this file, which the workers import by name.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from blocks.sweep import distributed
from blocks.sweep.distributed import SchedulerUnreachable, run_sweep

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
#: Where a worker process finds this module (``tests.sweep.test_distributed``).
PYTHONPATH = str(ROOT)

pytestmark = pytest.mark.slow


@dataclass(frozen=True)
class Task:
    index: int
    members: range
    sleep: float = 0.0
    fail: bool = False


@dataclass
class Result:
    metrics: dict[str, np.ndarray]
    errors: list[str | None]
    pid: int = 0
    signals: dict = field(default_factory=dict)
    seconds: float = 0.0


def run_stand_in(task: Task) -> Result:
    """One chunk: each member's square; member 5 has a fault; a failing task raises."""
    time.sleep(task.sleep)
    if task.fail:
        return 1 // 0
    members = np.array(task.members, dtype=float)
    errors = ["NonFiniteError: x is nan at t = 0.1 s" if m == 5 else None for m in task.members]
    return Result({"square": members**2}, errors, pid=os.getpid())


def failed_stand_in(task: Task, error: str) -> Result:
    n = len(task.members)
    return Result({"square": np.full(n, np.nan)}, [error] * n)


@dataclass
class Plan:
    tasks: list[Task]
    members: int


def plan(members: int = 24, chunk: int = 4, sleep: float = 0.0, fail=()) -> Plan:
    starts = range(0, members, chunk)
    tasks = [
        Task(i, range(s, min(s + chunk, members)), sleep, i in fail) for i, s in enumerate(starts)
    ]
    return Plan(tasks, members)


class FolderStore:
    """A store of one pickle per chunk, written atomically; a second write of a chunk fails."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        folder.mkdir(exist_ok=True)
        self.writes: list[int] = []

    def pending(self, plan: Plan) -> list[int]:
        return [t.index for t in plan.tasks if not (self.folder / f"{t.index}.pickle").exists()]

    def write(self, index: int, result: Result) -> None:
        path = self.folder / f"{index}.pickle"
        assert not path.exists(), f"chunk {index} written twice"
        staging = path.with_suffix(".partial")
        staging.write_bytes(pickle.dumps(result))
        os.replace(staging, path)
        self.writes.append(index)

    def results(self, plan: Plan) -> dict[int, Result]:
        return {
            t.index: pickle.loads((self.folder / f"{t.index}.pickle").read_bytes())
            for t in plan.tasks
        }


def squares(store: FolderStore, plan: Plan) -> np.ndarray:
    """The metric of every member, in member order, from the stored chunks."""
    return np.concatenate([r.metrics["square"] for r in store.results(plan).values()])


@pytest.fixture(autouse=True)
def stand_in(monkeypatch):
    monkeypatch.setattr(distributed, "failed_result", failed_stand_in)
    monkeypatch.setenv("PYTHONPATH", PYTHONPATH)


@dataclass
class Cluster:
    address: str
    monitor: object  # a Client of the test's own, to see the workers
    processes: list[subprocess.Popen]

    def worker_pids(self) -> dict[str, int]:
        return self.monitor.run(os.getpid)

    def kill_a_busy_worker(self, timeout: float = 30) -> int:
        """SIGKILL a worker that is running a task (waiting for one); its process id."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            busy = [a for a, keys in self.monitor.processing().items() if keys]
            if busy:
                pid = self.worker_pids()[busy[0]]
                os.kill(pid, signal.SIGKILL)
                return pid
            time.sleep(0.01)
        raise TimeoutError(f"no worker ran a task within {timeout} s")


@contextmanager
def dask_cluster(folder: Path, workers: int = 2) -> Iterator[Cluster]:
    """``dask scheduler`` and ``workers`` × ``dask worker`` as processes on 127.0.0.1."""
    from distributed import Client

    file = folder / "scheduler.json"
    log = open(folder / "cluster.log", "wb")  # noqa: SIM115 (closed below)
    # The scheduler's scratch folder in the test's, not dask-scratch-space in the system's temp.
    env = {**os.environ, "PYTHONPATH": PYTHONPATH, "DASK_TEMPORARY_DIRECTORY": str(folder)}
    local = ["--dashboard-address", "127.0.0.1:0", "--no-dashboard"]
    processes: list[subprocess.Popen] = []

    def start(*argv: str) -> None:
        processes.append(
            subprocess.Popen(
                [str(BIN / "dask"), *argv], stdout=log, stderr=log, env=env, cwd=folder
            )
        )

    try:
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", str(file),
              *local)  # fmt: skip
        wait_until(lambda: _address(file), 30, "the scheduler's file")
        for i in range(workers):
            start("worker", "--scheduler-file", str(file), "--nthreads", "1", "--nworkers", "1",
                  "--no-nanny", "--host", "127.0.0.1", "--local-directory", str(folder / f"w{i}"),
                  *local)  # fmt: skip
        with Client(_address(file), timeout=30, set_as_default=False) as monitor:
            monitor.wait_for_workers(workers, timeout=60)
            yield Cluster(_address(file), monitor, processes)
    finally:
        for process in processes:
            process.kill()
        for process in processes:
            process.wait(timeout=30)
        log.close()


def _address(file: Path) -> str | None:
    try:
        return json.loads(file.read_text())["address"]
    except (OSError, ValueError, KeyError):
        return None


def wait_until(condition: Callable[[], object], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"waited {timeout} s for {what}")
        time.sleep(0.05)


@pytest.fixture
def cluster(tmp_path) -> Iterator[Cluster]:
    """A cluster of this test's own (one that loses a worker)."""
    with dask_cluster(tmp_path) as running:
        yield running


@pytest.fixture(scope="module")
def shared_cluster(tmp_path_factory) -> Iterator[Cluster]:
    """A cluster for the tests that leave it as they found it."""
    with dask_cluster(tmp_path_factory.mktemp("cluster")) as running:
        yield running


def test_a_local_cluster_writes_every_chunk_once_and_closes(tmp_path):
    import multiprocessing

    the_plan = plan(members=24, chunk=4)
    store = FolderStore(tmp_path / "store")
    seen: list[tuple[int, int]] = []
    summary = run_sweep(
        the_plan, store, workers=2, progress=lambda k, n: seen.append((k, n)), run=run_stand_in
    )
    assert sorted(store.writes) == list(range(6))
    assert np.array_equal(squares(store, the_plan), np.arange(24.0) ** 2)
    assert (summary.members, summary.done, summary.computed) == (24, 24, 24)
    assert summary.failed == 1 and summary.workers == 2 and summary.complete
    assert seen[0] == (0, 24) and seen[-1] == (24, 24)
    assert [k for k, _ in seen] == sorted(k for k, _ in seen)
    assert len({r.pid for r in store.results(the_plan).values()}) == 2  # both workers ran
    assert multiprocessing.active_children() == []  # the cluster's processes are gone


def test_a_chunk_that_raises_is_recorded_failed_and_the_sweep_goes_on(shared_cluster, tmp_path):
    cluster = shared_cluster
    the_plan = plan(members=12, chunk=4, fail={2})
    store = FolderStore(tmp_path / "store")
    summary = run_sweep(the_plan, store, scheduler=cluster.address, run=run_stand_in)
    assert summary.complete and sorted(store.writes) == [0, 1, 2]
    error = summary.failed_chunks[2]
    assert error.startswith("ZeroDivisionError: integer division or modulo by zero (at ")
    assert "in run_stand_in" in error
    assert store.results(the_plan)[2].errors == [error] * 4
    assert summary.failed == 4 + 1  # the chunk's 4, and member 5's fault
    assert np.array_equal(squares(store, the_plan)[:8], np.arange(8.0) ** 2)


def test_a_worker_killed_in_the_middle_loses_no_member(cluster, tmp_path):
    the_plan = plan(members=40, chunk=4, sleep=0.3)
    store = FolderStore(tmp_path / "store")
    killed: list[int] = []

    def kill_a_busy_worker(k: int, n: int) -> None:
        if k == 0 or killed:
            return
        killed.append(cluster.kill_a_busy_worker(timeout=1))  # 2 chunks in flight per worker

    summary = run_sweep(
        the_plan, store, scheduler=cluster.address, progress=kill_a_busy_worker, run=run_stand_in
    )
    assert killed and summary.complete and not summary.failed_chunks
    assert sorted(store.writes) == list(range(10))  # exactly once each
    assert np.array_equal(squares(store, the_plan), np.arange(40.0) ** 2)
    pids = [r.pid for r in store.results(the_plan).values()]
    survivor = next(pid for pid in pids if pid != killed[0])
    assert pids[-1] == survivor  # the end of the sweep ran on the worker left
    assert len(cluster.worker_pids()) == 1


def test_a_sweep_stopped_on_the_client_resumes_with_only_the_missing_chunks(
    shared_cluster, tmp_path
):
    cluster = shared_cluster
    the_plan = plan(members=32, chunk=4, sleep=0.1)
    store = FolderStore(tmp_path / "store")

    def stop_after_two_chunks(k: int, n: int) -> None:
        if k >= 8:
            raise KeyboardInterrupt  # what Ctrl-C does in the client's main thread

    first = run_sweep(
        the_plan, store, scheduler=cluster.address, progress=stop_after_two_chunks,
        run=run_stand_in,
    )  # fmt: skip
    assert first.interrupted and not first.complete and first.done == 8
    assert sorted(store.writes) == [0, 1]
    wait_until(lambda: not any(cluster.monitor.processing().values()), 10, "the cancelled chunks")
    again = FolderStore(store.folder)
    second = run_sweep(the_plan, again, scheduler=cluster.address, run=run_stand_in)
    assert sorted(again.writes) == list(range(2, 8))
    assert (second.done, second.computed, second.complete) == (32, 24, True)
    assert np.array_equal(squares(again, the_plan), np.arange(32.0) ** 2)
    nothing_left = run_sweep(the_plan, again, scheduler=cluster.address, run=run_stand_in)
    assert (nothing_left.computed, nothing_left.workers) == (0, 0)  # no cluster was needed


def test_a_scheduler_that_cannot_be_reached_is_said_in_a_line(tmp_path):
    import dask
    import distributed  # noqa: F401 - its config defaults must be there before dask.config.set

    # (dask.config.set of a key under a section that is not there yet removes the whole
    # section on exit, the defaults distributed adds on import with it)
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        # dask's own message says which timeout it waited for: the one configured, not 30 s
        with pytest.raises(
            SchedulerUnreachable, match=r"cannot reach the scheduler at tcp://.*after 1 s"
        ):
            run_sweep(plan(), FolderStore(tmp_path), scheduler="tcp://127.0.0.1:9", run=abs)
        with pytest.raises(SchedulerUnreachable, match="invalid address"):
            run_sweep(plan(), FolderStore(tmp_path), scheduler="nowhere:::", run=abs)
