"""One chunk of a sweep as one members run: :func:`run_chunk` (a worker's whole job).

The chunk's members are loaded as one diagram whose swept parameters are
``Members`` (the structural ones at the chunk's shared value), with a single
recorder at the base step that records only the signals the metrics and
``keep`` read (the file's ``record`` and ``plots`` are dropped), and run with
the default engine: the compiled one where it applies and pays. The recorder's
rows are handed, a block of ticks at a time, to :class:`~.chunk_rows.ChunkRows`,
which reduces the metrics as they come (or keeps the signals of those that need
them whole) and keeps the ``keep`` rows: the run itself keeps no rows.

A member that fails does not fail the chunk. A members run stops at the first
faulty tick of any member; the member it names (a non-finite value names its
member) gets the error, and the others run again without it. A fault that
names no member (a block that raised), or a second fault, splits the members
in halves, each run on its own, down to single members if need be. A load that
fails for the chunk's values is split the same way. A lone member whose fault
names no member runs once more as a plain single run (no ``Members``: a block
that takes a value per member but cannot run with it is not the member's
fault). So every member ends with its metrics or its own error, as its own
single run would give.
"""

from __future__ import annotations

import re
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from blocks.diagram_file import DiagramFile, load_text
from blocks.diagram_file.files_read import file_digests
from blocks.engine.diagram import Diagram
from blocks.engine.engines import EngineError
from blocks.engine.members import Members
from blocks.engine.simulator import Simulator
from blocks.errors import (
    BlocksError,
    DiagramError,
    NonFiniteError,
    NothingRecordedWarning,
    SimulationError,
)
from blocks.sweep.chunk_rows import ChunkRows
from blocks.sweep.metrics import parse_metric, signal_names
from blocks.sweep.plan import ChunkTask

#: The recorder a chunk's run adds (the file's own is dropped).
RECORDER = "sweep_recorder"
#: Bytes of recorded rows a chunk's run fills before it hands them on (the compiled engine's
#: buffer): 256 Figure 1 members x 8 components take 256 ticks at a time.
BLOCK_BYTES = 4 * 2**20
_MEMBER = re.compile(r"of member (\d+)")


class InputChanged(BlocksError, RuntimeError):
    """A file the diagram reads (a table, an FMU, a module) is not the one the sweep planned."""


@dataclass
class ChunkResult:
    """What :func:`run_chunk` returns for a :class:`~blocks.sweep.plan.ChunkTask`: plain data.

    ``metrics[name]`` has one value per member (NaN where the member failed);
    ``signals[name]`` is members x kept rows x width (NaN where it failed);
    ``errors[i]`` is None for a member that ran to the end, else its error's
    text (``t = 1.2 s (tick 1200): block 'arm' output x[0] of member 17 = nan
    is not finite ...``; members are numbered over the whole sweep). ``seconds``
    is the wall time of the chunk, ``cpu_seconds`` the CPU time of the process
    that ran it meanwhile, ``engine`` the engine of its first members run,
    ``runs`` how many members runs it took (1 when no member failed).
    """

    index: int
    start: int
    stop: int
    metrics: dict[str, np.ndarray]
    signals: dict[str, np.ndarray]
    errors: list[str | None]
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    engine: str = ""
    runs: int = 0
    #: Why the chunk's task raised (no member's fault), or None: such a chunk is computed
    #: again by a resumed sweep.
    chunk_error: str | None = None

    @property
    def members(self) -> int:
        return self.stop - self.start

    @classmethod
    def empty(cls, task: ChunkTask) -> ChunkResult:
        """The result of ``task`` before anything ran: NaN everywhere, no errors yet."""
        n = task.members
        return cls(
            index=task.index,
            start=task.start,
            stop=task.stop,
            metrics={name: np.full(n, np.nan) for name in task.metrics},
            signals={
                name: np.full((n, task.rows, task.widths[name]), np.nan) for name in task.keep
            },
            errors=[None] * n,
        )

    @classmethod
    def failed(cls, task: ChunkTask, error: str) -> ChunkResult:
        """The result of a chunk whose task could not run: every member failed with ``error``."""
        result = cls.empty(task)
        result.errors = [error] * task.members
        result.chunk_error = error
        return result


def run_chunk(task: ChunkTask) -> ChunkResult:
    """Run the members of ``task`` as one members run; their metrics, kept rows and errors.

    A plain function of picklable data, for worker processes
    (``client.submit(run_chunk, task)``). Members that fail are recorded in
    ``errors`` and the others kept (see the module's docstring). It raises
    only for what is no member's fault: ``EngineError`` (the engine asked for
    cannot run the diagram), :class:`InputChanged` (a file the diagram reads is
    not the one planned) and ``KeyboardInterrupt`` (the run was interrupted:
    the chunk is not done).
    """
    started, cpu = time.perf_counter(), time.process_time()
    found = file_digests(task.files)
    changed = [
        f"{path}: {'changed' if found[path].startswith('sha256:') else found[path]} "
        "since the sweep was planned"
        for path, digest in task.files.items()
        if found[path] != digest
    ]
    if changed:
        raise InputChanged(
            f"{'; '.join(changed)} (the sweep's members would mix two versions of what the "
            "diagram reads)"
        )
    result = ChunkResult.empty(task)
    metrics = {name: parse_metric(text) for name, text in task.metrics.items()}
    needed = sorted(set(task.keep).union(*(signal_names(e) for e in metrics.values())))
    _Runner(task, metrics, needed, result).run(np.arange(task.members), exclude=True)
    result.seconds = time.perf_counter() - started
    result.cpu_seconds = time.process_time() - cpu
    return result


@dataclass
class _Runner:
    task: ChunkTask
    metrics: dict[str, Any]
    needed: list[str]
    result: ChunkResult
    parameters: dict[str, Any] = field(default_factory=dict)

    def run(self, members: np.ndarray, *, exclude: bool) -> None:
        """Run ``members`` (indices in the chunk) together; on a fault, as the module says."""
        if len(members) == 0:
            return
        failure = self.attempt(members)
        if failure is None:
            return
        message, named = failure
        if len(members) == 1:
            if named is None:  # not a member's non-finite value: its single run has the word
                failure = self.attempt(members, single=True)
                message = failure[0] if failure else message
            if failure is not None:
                self.fail(members[0], message)
            return
        rest = members
        if named is not None and 0 <= named < len(members):
            self.fail(members[named], message)
            rest = np.delete(members, named)
            if exclude:
                self.run(rest, exclude=False)
                return
        half = len(rest) // 2
        self.run(rest[:half], exclude=True)
        self.run(rest[half:], exclude=True)

    def attempt(
        self, members: np.ndarray, *, single: bool = False
    ) -> tuple[str, int | None] | None:
        """One members run of ``members``: None when it completed, else (message, member named).

        ``single``: one member as a single run (plain values, not ``Members``).
        """
        task = self.task
        overrides = dict(task.overrides) | dict(task.structural)
        for name, values in task.values.items():
            given = [float(v) for v in values[members]]
            overrides[name] = given[0] if single else Members(given)
        try:
            file = _load(task, overrides)
            diagram = with_recorder(file.diagram, self.needed)
            sim = Simulator(
                diagram,
                base_step=file.base_step,
                engine=task.engine,
                threads=task.threads,
                solver=file.solver,
                members=None if single else len(members),
                record_block_bytes=BLOCK_BYTES,
            )
        except EngineError:
            raise
        except DiagramError as exc:
            return str(exc), None
        recorder = diagram.blocks.get(RECORDER)
        rows = ChunkRows(
            list(zip(self.needed, recorder.widths, strict=True)) if recorder else [],
            self.metrics,
            file.parameters,
            len(members),
            keep=task.keep,
            decimate=task.decimate,
        )
        self.result.runs += 1
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NothingRecordedWarning)
                results = sim.run(task.duration, consumers={RECORDER: rows} if recorder else None)
        except SimulationError as exc:
            found = _MEMBER.search(exc.message) if isinstance(exc, NonFiniteError) else None
            return exc.message, int(found.group(1)) if found else None
        self.result.engine = self.result.engine or sim.engine.name
        if results.status == "interrupted":
            raise KeyboardInterrupt
        self.keep(members, rows)
        return None

    def keep(self, members: np.ndarray, taken: ChunkRows) -> None:
        """Store the metrics and kept rows of a members run of ``members``."""
        task, out = self.task, self.result
        values, failed = taken.metrics()
        for name, v in values.items():
            out.metrics[name][members] = v
        for name, message in failed.items():
            for i in members:
                self.fail(i, f"metric {name!r}: {message}", erase=False)
        for name, rows in taken.kept().items():
            if rows.shape[1:] != (task.rows, task.widths[name]):
                for i in members:
                    self.fail(
                        i,
                        f"kept signal {name}: {rows.shape[1]} rows of width {rows.shape[2]}, "
                        f"where the sweep keeps {task.rows} of width {task.widths[name]}",
                    )
                continue
            out.signals[name][members] = rows

    def fail(self, member: int, message: str, *, erase: bool = True) -> None:
        """Member ``member`` (in the chunk) failed: its error, numbered over the sweep.

        ``erase``: its values are NaN (a metric that fails keeps the other metrics).
        """
        number = self.task.start + int(member)
        text = _MEMBER.sub(f"of member {number}", message)
        previous = self.result.errors[member]
        self.result.errors[member] = text if previous is None else f"{previous}; {text}"
        if not erase:
            return
        for values in self.result.metrics.values():
            values[member] = np.nan
        for rows in self.result.signals.values():
            rows[member] = np.nan


def _load(task: ChunkTask, overrides: dict[str, Any]) -> DiagramFile:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NothingRecordedWarning)
        return load_text(
            task.diagram_text,
            task.diagram_path,
            overrides=overrides,
            duration=task.duration,
            folder=Path(task.diagram_path).parent,
        )


def with_recorder(diagram: Diagram, signals: list[str]) -> Diagram:
    """``diagram`` without its recorders, recording ``signals`` at the base step instead.

    The blocks are the same objects (a loaded diagram is fresh for each run).
    """
    bare = diagram.without_recorders()  # a subsystem's outputs (controller.Fa) recorded too
    if signals:
        bare.record(*signals, recorder=RECORDER)
    return bare
