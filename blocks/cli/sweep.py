"""``blocks sweep``: run a diagram over a grid or a sample of parameters on a Dask cluster.

The sweep is cut into chunks of members; each chunk is one members run on a
worker, and its result is written into the Zarr folder ``--out`` as it
arrives. Ctrl-C or SIGTERM stops the sweep with the chunks written kept (exit
130 and 143); ``--resume`` computes only the chunks missing. Mistakes of the
user (the diagram, the sweep's values, an ``--out`` that holds another sweep,
a scheduler that cannot be reached) are one line and exit code 2.
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from blocks.cli.common import add_diagram_argument, output_folder
from blocks.cli.main import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_RUN_FAILED,
    EXIT_TERMINATED,
    UsageError,
)
from blocks.cli.progress import WIDTH, ProgressBar

if TYPE_CHECKING:
    from blocks.cli.progress import StopSignals
    from blocks.sweep.distributed import SweepSummary


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "sweep",
        help="run a parameter sweep on a Dask cluster; results in a Zarr folder",
        description="Run DIAGRAM once per member of its sweep (the file's `sweep:` section, "
        "and --set NAME='{linspace: [500, 2000, 8]}' for a swept value) in chunks of members "
        "on a Dask cluster: a local one on all cores, or the one of --scheduler. Each chunk's "
        "metrics and kept signals are written into DIR (Zarr) as it finishes. Ctrl-C or "
        "SIGTERM stops the sweep and keeps the chunks written; --resume computes the rest.",
    )
    add_diagram_argument(parser)
    parser.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes of the local cluster (default: one per core)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask cluster of this scheduler (tcp://host:8786) instead of a local one",
    )
    parser.add_argument(
        "--out", metavar="DIR", default="sweep", help="the results' Zarr folder (default: ./sweep)"
    )
    parser.add_argument(
        "--metric",
        action="append",
        metavar="NAME=EXPR",
        help="a metric, one number per member, as the file's sweep: metrics: write them "
        "(F_max='max(abs(arm.F[0]))'); adds to or replaces the file's (repeatable). With no "
        "metric and nothing kept, the sweep measures final(x) and max(abs(x)) of each "
        "signal x the file plots (else of each it records)",
    )
    parser.add_argument("--chunk", type=int, metavar="M", help="members per chunk")
    parser.add_argument(
        "--resume", action="store_true", help="continue the sweep in DIR: compute what it lacks"
    )
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated time of a member (default: the file's)",
    )
    parser.add_argument(
        "--engine",
        choices=("auto", "compiled", "python", "interpreted"),
        default="auto",
        help="how each chunk's members run ticks (as for blocks run); default auto",
    )
    parser.add_argument(
        "--no-plots",
        action="store_true",
        help="do not draw the metrics' figures (DIR/plots/METRIC.png) when the sweep completes",
    )
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.cli.progress import StopSignals

    with StopSignals() as stop:
        try:
            return _sweep(args, stop)
        except KeyboardInterrupt:  # before the sweep started: nothing was computed
            if stop.received == signal.SIGTERM:
                print("blocks sweep: terminated by SIGTERM before the sweep", file=sys.stderr)
                return EXIT_TERMINATED
            raise


def _sweep(args: argparse.Namespace, stop: StopSignals) -> int:
    from blocks.sweep.distributed import SchedulerUnreachable, run_sweep
    from blocks.sweep.plan import plan_sweep

    _check_numbers(args)
    out = output_folder(Path(args.out), "--out", make=False)  # a file in the way: said first
    plan = plan_sweep(
        args.diagram,
        sets=args.set,
        metrics=args.metric,
        chunk=args.chunk,
        duration=args.duration,
        engine=args.engine,
        threads=None if args.scheduler else 1,  # the local cluster has a worker per core
    )
    if plan.default_metrics:
        print(_defaults_note(plan.metrics), file=sys.stderr)
    stored = {name: path for name, path in plan.metric_paths.items() if path != "online"}
    if stored:
        print(_stored_note(stored), file=sys.stderr)
    store = _store(out, plan, resume=args.resume)
    bar = MembersBar()
    try:
        summary = run_sweep(
            plan, store, scheduler=args.scheduler, workers=args.workers, progress=bar
        )
    except SchedulerUnreachable as exc:
        raise UsageError(f"--scheduler {args.scheduler}: {exc}") from None
    finally:
        bar.finish()
    code = _report(args, summary, len(store.errors()), out, stop)
    if summary.complete and not args.no_plots:
        _draw(store, out)
    return code


def _defaults_note(metrics: list[str]) -> str:
    """What a sweep that names no metric measures."""
    shown = ", ".join(metrics[:6]) + (f", ... ({len(metrics)} in all)" if len(metrics) > 6 else "")
    return (
        "blocks sweep: note: no metric given (--metric NAME=EXPR, or the file's sweep: "
        f"metrics:): measuring final(x) and max(abs(x)) of each signal the file plots (else "
        f"records): {shown}"
    )


def _stored_note(stored: dict[str, str]) -> str:
    """The metrics whose chunks keep whole signals, and why (the others keep none)."""
    said = "; ".join(f"{name} ({path.removeprefix('stored: ')})" for name, path in stored.items())
    return (
        "blocks sweep: note: each chunk keeps every row of the signals these metrics read, "
        f"to reduce them at its end: {said}"
    )


#: Figures listed one a line up to this many; more are said in one line.
LISTED_FIGURES = 8


def _draw(store: Any, out: Path) -> None:
    """The metrics' figures of a complete sweep; a figure that cannot be drawn is a note."""
    from blocks.errors import BlocksError
    from blocks.sweep.plots import draw_sweep_plots

    try:
        paths = draw_sweep_plots(store.dataset(), out / "plots")
    except (BlocksError, ValueError, OSError) as exc:
        print(f"blocks sweep: note: the figures were not drawn: {exc}", file=sys.stderr)
        return
    if len(paths) > LISTED_FIGURES:
        print(f"wrote {len(paths)} figures in {out / 'plots'}/ (METRIC.png each)")
        return
    for path in paths:
        print(f"wrote {path}")


def _check_numbers(args: argparse.Namespace) -> None:
    if args.workers is not None and args.scheduler:
        raise UsageError(
            "--workers applies to the local cluster; with --scheduler the cluster's own "
            "workers run the sweep: give one or the other"
        )
    for option, value in (("--workers", args.workers), ("--chunk", args.chunk)):
        if value is not None and value < 1:
            raise UsageError(f"{option} {value}: give a whole number of at least 1")
    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration {args.duration:g}: give a positive number of seconds")


def _store(out: Path, plan: Any, *, resume: bool) -> Any:
    """The sweep's store in ``out``: the one there with ``--resume``, else a new one."""
    from blocks.sweep.distributed import chunk_members
    from blocks.sweep.store import PLAN_FILE, SweepStore, SweepStoreError

    try:
        if (out / PLAN_FILE).exists():
            store = SweepStore.open(out)
            store.check(plan)  # another sweep's: said
            if not resume:
                done = sum(chunk_members(plan, i) for i in store.done())
                raise UsageError(
                    f"--out {out}: holds this sweep already ({done} of {plan.members} members "
                    "done): add --resume to continue it, or give another folder"
                )
            missing = store.missing()  # sizes; the resume reads every file too
            if missing:
                index, why = next(iter(missing.items()))
                many = len(missing) > 1
                print(
                    f"blocks sweep: note: {len(missing)} chunk{'s' if many else ''} written "
                    f"before {'lack' if many else 'lacks'} data: computed again (chunk {index}: "
                    f"{why})",
                    file=sys.stderr,
                )
            return store
        if resume:
            print(f"blocks sweep: note: no sweep to resume in {out}/: starting", file=sys.stderr)
        return SweepStore.create(out, plan)
    except SweepStoreError as exc:
        raise UsageError(f"--out {out}: {exc}") from None
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot write it: {exc.strerror}") from None


def _report(
    args: argparse.Namespace, summary: SweepSummary, failed: int, out: Path, stop: StopSignals
) -> int:
    """The last lines: members done and failed (of every run of the sweep), this run's
    members and time, where the results are; the exit code."""
    computed = f"{summary.computed} computed"
    if summary.computed:
        workers = f"{summary.workers} worker{'s' if summary.workers != 1 else ''}"
        computed += f" in {summary.seconds:.1f} s ({summary.throughput:.3g} members/s on {workers})"
    print(
        f"{Path(args.diagram).stem}: {summary.done} of {summary.members} members done, "
        f"{failed} failed, {computed}; results in {out}/ (Zarr)"
    )
    for index, error in sorted(summary.failed_chunks.items()):
        print(f"blocks sweep: chunk {index} failed: {error}", file=sys.stderr)
    if summary.complete:
        return EXIT_RUN_FAILED if summary.failed_chunks else EXIT_OK
    why = f"stopped by {stop.name or 'SIGINT'}" if summary.interrupted else "incomplete"
    print(
        f"blocks sweep: {why}: {summary.members - summary.done} members not computed; "
        f"resume with: {resume_command(args)}",
        file=sys.stderr,
    )
    if not summary.interrupted:
        return EXIT_RUN_FAILED
    return EXIT_TERMINATED if stop.received == signal.SIGTERM else EXIT_INTERRUPTED


def resume_command(args: argparse.Namespace) -> str:
    """The command line that continues this sweep."""
    words = ["blocks", "sweep", args.diagram]
    for item in args.set or []:
        words += ["--set", item]
    for item in args.metric or []:
        words += ["--metric", item]
    for option, value in (
        ("--chunk", args.chunk),
        ("--duration", args.duration),
        ("--scheduler", args.scheduler),
        ("--workers", args.workers),
        ("--engine", None if args.engine == "auto" else args.engine),
    ):
        if value is not None:
            words += [option, f"{value:g}" if isinstance(value, float) else str(value)]
    return shlex.join([*words, "--out", args.out, "--resume"])


class MembersBar(ProgressBar):
    """``progress(done, members)`` drawn as ``[###---]  40%  24 of 64 members, 9.1/s, 3 s to go``.

    The throughput counts the members computed since the first call (a resumed
    sweep's earlier chunks do not count), and the time left follows from it.
    """

    def __init__(self, stream=None, clock=time.perf_counter, delay: float | None = None) -> None:
        extra = {} if delay is None else {"delay": delay}
        super().__init__(0.0, stream=stream, clock=clock, **extra)
        self.first: int | None = None

    def __call__(self, k: int, n: int) -> None:
        if self.first is None:
            self.first = k
            self.started = self.clock()
        elapsed = self.clock() - self.started
        if elapsed < self.delay or n <= 0:
            return
        fraction = min(1.0, k / n)
        rate = (k - self.first) / elapsed if elapsed > 0 else 0.0
        left = f"{(n - k) / rate:.0f} s to go" if rate > 0 else "time left unknown"
        text = (
            f"[{'#' * round(WIDTH * fraction):<{WIDTH}}] {fraction:4.0%}  "
            f"{k} of {n} members, {rate:.3g} members/s, {left}"
        )
        self.show(text, fraction, clear="\033[K")  # the line shortens as the time left does
