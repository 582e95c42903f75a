"""A sweep's chunks run on a Dask cluster; each result is written by the client as it arrives.

:func:`run_sweep` submits one task per chunk the store still lacks, a few per
worker thread at a time, and writes each chunk's result into the store on the
client as soon as it completes: workers need no shared file system, and each
chunk is written exactly once. By default the cluster is a local one on all
cores (one single-threaded worker process per core, on 127.0.0.1, no
dashboard, every connection TLS with credentials made for this sweep alone);
given a scheduler address, the sweep runs on that cluster.

What goes wrong, and what happens:

* a worker dies in the middle of a chunk: the scheduler runs the chunk again
  on another worker (up to its ``distributed.scheduler.allowed-failures``);
* a chunk's task raises (not a member's fault, which the chunk records itself):
  it is run once more, then recorded as failed for all its members, with the
  error, and the sweep goes on;
* Ctrl-C or SIGTERM (a ``KeyboardInterrupt`` in the main thread): the tasks in
  flight are cancelled and the summary says ``interrupted``; the chunks written
  stay, and a later run over the same store computes only the missing ones. A
  signal that arrives while a chunk is being written waits until it is written.

The client and the cluster are closed on every path.

Example::

    plan = plan_sweep("diagrams/pid_multirate.yaml", sets=["Kp={linspace: [1, 5, 64]}"])
    store = SweepStore.create("sweep-out", plan)
    summary = run_sweep(plan, store, workers=2)
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import tempfile
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from blocks.errors import BlocksError

#: How often a chunk whose task raised is run again before it is recorded as failed.
RETRIES = 1
#: Chunks submitted per worker thread: one running, one queued, so that no worker waits.
IN_FLIGHT_PER_THREAD = 2
#: The local cluster's background work, made rarer: what its periodic callbacks cost is CPU
#: the chunks do not get (about 3 % of each worker's and 5 % of a core in the client's
#: process at dask's defaults, 0.5 % and 1 % so). No worker profiles (no dashboard shows
#: them), the event loops' health looked at every second (not 20 ms), the machine's load
#: (for dashboards) every 5 s, each worker's memory against its limits every 0.5 s.
QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "500ms",
}


class SchedulerUnreachable(BlocksError, ConnectionError):
    """The scheduler given by its address cannot be reached (or the address is not one)."""


@dataclass
class SweepSummary:
    """What a call of :func:`run_sweep` did.

    ``done`` counts the members whose chunk is in the store, written by this
    call or an earlier one; ``computed`` and ``failed`` count this call's
    members, and ``failed_chunks`` holds the error of each chunk whose task
    raised (its members are in ``failed``).
    """

    members: int
    done: int
    computed: int = 0
    failed: int = 0
    failed_chunks: dict[int, str] = field(default_factory=dict)
    seconds: float = 0.0
    workers: int = 0
    interrupted: bool = False

    @property
    def complete(self) -> bool:
        return self.done >= self.members

    @property
    def throughput(self) -> float:
        """Members computed per second of wall time (0 before any)."""
        return self.computed / self.seconds if self.seconds > 0 else 0.0


def run_sweep(
    plan: Any,
    store: Any,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    run: Callable[[Any], Any] | None = None,
) -> SweepSummary:
    """Compute the chunks of ``plan`` that ``store`` lacks; write each into ``store``.

    ``scheduler`` is the address of a running scheduler (``tcp://host:8786``);
    without it a local cluster of ``workers`` processes (default: one per core)
    is started and closed again. ``progress(done, members)`` is called before
    the first chunk and after each chunk written. ``run`` is the function a
    worker calls on a chunk's task (default :func:`blocks.sweep.chunk.run_chunk`).
    Raises :class:`SchedulerUnreachable` if the scheduler cannot be reached.
    """
    if run is None:
        from blocks.sweep.chunk import run_chunk as run
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    pending = list(store.pending(plan))  # indices: each task is made when it is submitted
    left = sum(chunk_members(plan, index) for index in pending)
    summary = SweepSummary(members=plan.members, done=plan.members - left)
    if progress is not None:
        progress(summary.done, summary.members)
    if not pending:
        return summary
    started = time.perf_counter()
    try:
        with contextlib.ExitStack() as stack:
            client = _connect(stack, scheduler, workers)
            summary.workers = len(client.nthreads())
            _compute(client, run, plan, pending, store, summary, progress)
    except KeyboardInterrupt:
        summary.interrupted = True
    summary.seconds = time.perf_counter() - started
    return summary


def _connect(stack: contextlib.ExitStack, scheduler: str | None, workers: int | None) -> Any:
    """A client of the given scheduler, or of a new local cluster; both closed by ``stack``.

    The given scheduler is reached with dask's own security settings (its
    configuration's ``distributed.comm.tls.*``: docs/sweeps.md). The local
    cluster is this sweep's alone: see :func:`local_cluster`.
    """
    from distributed import Client

    if scheduler:
        try:  # waits up to dask's distributed.comm.timeouts.connect (30 s unless set)
            client = Client(scheduler, set_as_default=False)
        except (OSError, ValueError, TypeError) as exc:
            raise SchedulerUnreachable(f"cannot reach the scheduler at {scheduler}: {exc}") from exc
        stack.callback(client.close)
        return client
    cluster, security = local_cluster(stack, workers or cores())
    client = Client(cluster, security=security, set_as_default=False)
    stack.callback(client.close)
    return client


def local_cluster(stack: contextlib.ExitStack, workers: int) -> tuple[Any, Any]:
    """A ``LocalCluster`` that only this process can use, and the ``Security`` to reach it;
    ``stack`` closes it and removes its folder.

    Every comm (scheduler, nannies, workers) is TLS with mutual authentication
    by a key and certificate made for this sweep alone (``Security.temporary``:
    in memory, handed to the worker processes through their start pipe; dask
    writes them for OpenSSL into a folder of mode 0700 of its own and deletes
    it at once), so a process without them can neither connect nor run code;
    everything listens on 127.0.0.1 only; the HTTP servers serve the health
    route alone (no dashboard, no worker logs or call stacks); the workers'
    folder (what they spill) is a temporary one of mode 0700, removed at the end.
    """
    import dask
    from distributed import LocalCluster
    from distributed.security import Security

    folder = stack.enter_context(tempfile.TemporaryDirectory(prefix="blocks-sweep-"))
    security = Security.temporary()
    only_health = ["distributed.http.health"]
    with dask.config.set(
        {
            "distributed.scheduler.http.routes": only_health,
            "distributed.worker.http.routes": only_health,
        }
        | QUIET
    ):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            protocol="tls://",
            host="127.0.0.1",
            security=security,
            dashboard_address="127.0.0.1:0",  # the health route only, on a free port
            scheduler_kwargs={"dashboard": False, "local_directory": folder},
            # Dask's own errors as a cluster stops (a worker's heartbeat to a scheduler that
            # is going, after Ctrl-C) are not the user's: the sweep reports what it lost.
            silence_logs=logging.CRITICAL,
            preload=[__name__],  # dask_setup below: Ctrl-C is the client's
            local_directory=folder,
        )
    stack.callback(cluster.close)
    return cluster, security


def _compute(client, run, plan, pending, store, summary: SweepSummary, progress) -> None:
    """Submit the pending chunks a window at a time; write each result as it completes.

    Only the tasks in flight are held (a task is made from the plan when submitted).
    """
    from distributed import as_completed

    prefix = f"blocks-sweep-{uuid.uuid4().hex[:12]}"
    queue = deque(sorted(pending))
    in_flight: dict[Any, tuple[int, Any]] = {}
    completed = as_completed(loop=client.loop)

    def submit() -> None:
        limit = max(2, IN_FLIGHT_PER_THREAD * sum(client.nthreads().values()))
        while queue and len(in_flight) < limit:
            index = queue.popleft()
            task = plan.tasks[index]
            future = client.submit(run, task, key=f"{prefix}-{index}", pure=False, retries=RETRIES)
            in_flight[future] = (index, task)
            completed.add(future)

    submit()
    try:
        for future in completed:
            index, task = in_flight.pop(future)
            if future.status == "cancelled":  # the cluster dropped it: left to --resume
                continue
            try:
                result = future.result()
            except Exception as exc:  # the task raised: its members failed
                error = describe(exc, future)
                summary.failed_chunks[index] = error
                result = failed_result(task, error)
            future.release()
            size = member_count(task)
            with _signals_deferred():  # the chunk on disk and counted, or neither
                store.write(index, result)
                summary.done += size
                summary.computed += size
                summary.failed += failed_members(result)
            if progress is not None:
                progress(summary.done, summary.members)
            submit()
    finally:
        if in_flight:
            client.cancel(list(in_flight))


def dask_setup(worker: Any) -> None:
    """The local cluster's workers ignore SIGINT: Ctrl-C in a terminal reaches the whole
    process group, and it is the client that stops the sweep (and then the workers)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def chunk_members(plan: Any, index: int) -> int:
    """How many members chunk ``index`` of ``plan`` runs (from its chunking, when it has one:
    no task is made)."""
    chunking = getattr(plan, "chunking", None)
    if chunking is None:
        return member_count(plan.tasks[index])
    start, stop = chunking.bounds(index)
    return stop - start


def member_count(task: Any) -> int:
    """How many members a chunk's task runs."""
    members = task.members
    return members if isinstance(members, int) else len(members)


def failed_result(task: Any, error: str) -> Any:
    """The result of a chunk whose task raised: every member failed with ``error``."""
    from blocks.sweep.chunk import ChunkResult

    return ChunkResult.failed(task, error)


def failed_members(result: Any) -> int:
    """How many members of a chunk's result failed."""
    return sum(1 for error in result.errors if error)


def describe(exc: BaseException, future: Any = None) -> str:
    """``Type: message (at file:line in function)``: the innermost frame of the task's traceback."""
    import traceback

    text = f"{type(exc).__name__}: {exc}"
    tb = future.traceback() if future is not None else exc.__traceback__
    frames = traceback.extract_tb(tb) if tb is not None else []
    if frames:
        last = frames[-1]
        text += f" (at {os.path.basename(last.filename)}:{last.lineno} in {last.name})"
    return text


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM held back while a chunk is written, then handled as they would be."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[tuple[int, Any]] = []
    previous = {signum: signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)}
    for signum in previous:
        signal.signal(signum, lambda signum, frame: noted.append((signum, frame)))
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if noted:
        signum, frame = noted[0]
        handler = previous[signum]
        if callable(handler):
            handler(signum, frame)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(signum)  # SIGINT's default handler is Python's, so: SIGTERM
