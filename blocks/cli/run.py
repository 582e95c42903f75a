"""``blocks run``: simulate a diagram file and write its results and plots.

The output folder holds one run: results, the diagram's copy and the PNGs are
written into a staging folder beside it and swapped in whole
(:func:`blocks.engine.results.replacing`). The staging folder is made before the
run, and the recorders stream their rows into it as the run goes, so that
Ctrl-C and SIGTERM, which stop the run at the next tick, leave one chunk of
rows and the metadata to write (exit 130 and 143). Files whose cost grows with
the run (CSV, npz, plots) are written only up to a bound, each one left out
with a note.
"""

from __future__ import annotations

import argparse
import signal
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from blocks.cli.common import add_diagram_argument, default_diagram, output_folder, parse_sets
from blocks.cli.main import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_RUN_FAILED,
    EXIT_TERMINATED,
    UsageError,
)

if TYPE_CHECKING:
    from blocks.cli.progress import ProgressBar, StopSignals
    from blocks.diagram_file import DiagramFile
    from blocks.engine.results import Results
    from blocks.engine.simulator import Simulator
    from blocks.errors import SimulationError

#: Most rows (times members) whose plots a run draws at its end; `blocks plot` draws any.
PLOT_MAX_ROWS = 1_000_000


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "run",
        help="simulate a diagram; write results (npz, csv, metadata.json) and plots",
        description="Simulate a diagram file and write DIR/results.npz, results.csv, "
        "metadata.json, a copy of the diagram and its plots as PNG. A long run keeps its rows "
        "in the .npy files it streamed them into (time-0.npy, rows-0.npy), and writes its CSV "
        "and plots only up to a size (`blocks export`, `blocks plot` write them). Without a "
        "diagram, run the shipped Figure 1 diagram. Ctrl-C or SIGTERM stops the run and keeps "
        "what was computed. DIR is replaced whole: it must hold nothing but "
        "an earlier run's files.",
    )
    add_diagram_argument(parser, optional=True)
    parser.add_argument(
        "--out", metavar="DIR", default="results", help="output folder (default: ./results)"
    )
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated time in seconds (default: the file's)",
    )
    parser.add_argument("--no-plots", action="store_true", help="do not draw the plots")
    parser.add_argument(
        "--profile", action="store_true", help="print where the time went, block by block"
    )
    parser.add_argument(
        "--engine",
        choices=("auto", "compiled", "python", "interpreted"),
        default="auto",
        help="how the ticks run: compiled (numba), python (generated Python), interpreted; "
        "auto compiles where the diagram allows and compiling pays (default)",
    )
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.cli.progress import run_stoppably

    return run_stoppably("run", lambda stop: _run(args, stop))


def _run(args: argparse.Namespace, stop: StopSignals) -> int:
    from blocks.cli.progress import ProgressBar
    from blocks.diagram_file import load_diagram
    from blocks.engine.engines import EngineError
    from blocks.engine.profiling import attach_profiler
    from blocks.engine.results import ResultsFolderError, check_replaceable, replacing
    from blocks.engine.simulator import Simulator

    path = Path(args.diagram) if args.diagram else default_diagram()
    if not args.diagram:
        print(f"blocks run: no diagram given: running {path}", file=sys.stderr)
    loaded = load_diagram(path, overrides=parse_sets(args.set), duration=args.duration)
    for warning in loaded.warnings:
        print(warning, file=sys.stderr)
    if loaded.duration is None:
        raise UsageError(f"{path} gives no duration: add `duration:` or use --duration S")
    if not loaded.recorded:
        print(f"blocks run: note: {path} records no signals", file=sys.stderr)
    output_folder(Path(args.out), "--out", make=False)  # a file in the way: said first
    # A profile times the blocks one by one: the interpreted loop, where each is a call.
    engine = "interpreted" if args.profile else args.engine
    simulator = Simulator(
        loaded.diagram, base_step=loaded.base_step, engine=engine, solver=loaded.solver
    )
    try:
        choice = simulator.prepare(simulator.ticks_for(loaded.duration))
    except EngineError as exc:  # --engine compiled on a diagram that cannot compile
        raise UsageError(f"--engine {engine}: {exc.message}") from None
    if choice.note:
        print(f"blocks run: note: {choice.note}", file=sys.stderr)
    out = output_folder(Path(args.out), "--out")
    try:
        check_replaceable(out)  # before the run, so that no run is lost to the folder
    except ResultsFolderError as exc:
        raise UsageError(f"--out {exc}") from None
    profiler = attach_profiler(simulator) if args.profile else None
    progress = ProgressBar(loaded.duration)
    plots = [] if args.no_plots else loaded.plots
    run = _Run()
    swapped: list[bool] = []
    try:
        with replacing(out, lambda: swapped.append(True), keep_failed=True) as staging:
            _simulate(run, simulator, loaded, staging, stop, progress)
            if run.results is None:
                raise _NothingToSave
            _save(run, run.results, path, plots, out, staging)
    except _NothingToSave:
        pass
    except (OSError, MemoryError, ResultsFolderError) as exc:
        if run.failure is not None:
            print(f"blocks run: {run.failure}", file=sys.stderr)
        reason = "out of memory" if isinstance(exc, MemoryError) else exc
        print(f"blocks run: cannot write the results into {out}/: {reason}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt:
        if run.results is None:  # before the run: nothing was written
            raise
        if swapped:  # a second signal while saving
            done = f"the save had finished: the results are in {out}/"
        else:
            done = f"the save was abandoned: {out}/ holds what it held before"
        print(f"blocks run: {stop.name or 'interrupted'}: {done}", file=sys.stderr)
        return EXIT_TERMINATED if stop.received == signal.SIGTERM else EXIT_INTERRUPTED
    return _report(run, loaded, out, stop, profiler)


def _report(run: _Run, loaded: DiagramFile, out: Path, stop: StopSignals, profiler: Any) -> int:
    """Say what the run did and what its save wrote; the exit code."""
    results, failure = run.results, run.failure
    if results is not None:
        for png in run.pngs:
            print(f"wrote {png}")
        for note in run.notes:
            if note.startswith("results.csv not written"):
                note += f"; `blocks export {out} --csv` writes it"
            print(f"blocks run: note: {note}", file=sys.stderr)
        if run.plot_problem:
            print(f"blocks run: plots not drawn: {run.plot_problem}", file=sys.stderr)
        if stop.received is not None and results.status != "interrupted":
            print(
                f"blocks run: {stop.name} came after the run; the save was finished first",
                file=sys.stderr,
            )
    rows = len(results.t) if results is not None else 0
    wall = results.metadata.get("wall_time_s", 0.0) if results is not None else 0.0
    if failure is not None:
        print(f"blocks run: {failure}", file=sys.stderr)
        if results is not None:
            print(
                f"blocks run: the results up to the failure ({rows} rows) are in {out}/",
                file=sys.stderr,
            )
        return EXIT_RUN_FAILED
    if profiler is not None:
        print(profiler.table(wall))
    status = results.status
    interrupted = status == "interrupted"
    reached = results.t[-1] if interrupted and rows else loaded.duration
    by = f" by {stop.name}" if interrupted and stop.received == signal.SIGTERM else ""
    print(
        f"{loaded.diagram.name}: {status}{by}, {reached:g} s simulated in {wall:.2f} s; "
        f"{rows} rows of {len(results.signals)} signals in {out}/"
    )
    if not interrupted:
        return EXIT_OK
    return EXIT_TERMINATED if stop.received == signal.SIGTERM else EXIT_INTERRUPTED


class _NothingToSave(Exception):
    """The run gave no results (it failed before its first tick): the old folder stays."""


@dataclass
class _Run:
    """What a run gave and what its save wrote: the PNGs, the notes on files left out."""

    results: Results | None = None
    failure: SimulationError | None = None
    pngs: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    plot_problem: str | None = None


def _simulate(
    run: _Run,
    simulator: Simulator,
    loaded: DiagramFile,
    staging: Path,
    stop: StopSignals,
    progress: ProgressBar,
) -> None:
    """Run the diagram, its rows streamed into ``staging``; the results (or failure) in ``run``."""
    from blocks.errors import NothingRecordedWarning, SimulationError

    try:
        with warnings.catch_warnings():  # said above, in the command's own words
            warnings.simplefilter("ignore", NothingRecordedWarning)
            run.results = simulator.run(
                loaded.duration,
                progress=stop.watch(progress),
                metadata=loaded.metadata(),
                stream_to=staging,
            )
    except SimulationError as exc:
        run.failure = exc
        run.results = exc.results
    finally:
        stop.defer()
        progress.finish()


def _save(
    run: _Run, results: Results, diagram: Path, plots: list, out: Path, staging: Path
) -> None:
    """Write the run into ``staging`` (swapped in as ``out``): results, the diagram, the plots.

    The rows are there already (streamed as the run went). What the disk or the
    memory cannot take beyond the rows and metadata.json (results.npz,
    results.csv, the diagram's copy, the plots) is left out with a note, so that
    a save keeps what is on disk.
    """
    from blocks.engine.results import write_new

    results.write_into(staging, run.notes)
    suffix = diagram.suffix.lower()
    copy = "diagram.yaml" if suffix in ("", ".yaml", ".yml") else f"diagram{suffix}"
    try:
        write_new(staging / copy, diagram.read_bytes())  # an .ssp stays a zip named .ssp
    except (OSError, MemoryError) as exc:
        (staging / copy).unlink(missing_ok=True)
        run.notes.append(f"{copy} not written: {_reason(exc)}")
    names, run.plot_problem = _draw(results, plots, out, staging)
    run.pngs = [out / name for name in names]


def _reason(exc: OSError | MemoryError) -> str:
    return "out of memory" if isinstance(exc, MemoryError) else exc.strerror or str(exc)


def _draw(results: Results, plots: list, out: Path, folder: Path) -> tuple[list[str], str | None]:
    """Draw the plots into ``folder``: the PNG names, and what kept them from being drawn.

    A run of more than :data:`PLOT_MAX_ROWS` rows is not drawn at its end (drawing
    costs about a second for each few million points): ``blocks plot`` draws it.
    """
    from blocks.engine.results import write_new
    from blocks.plotting import PlotError, render_plots

    if not plots:
        return [], None
    rows = len(results.t) * (results.members or 1)
    if rows > PLOT_MAX_ROWS:
        return [], (
            f"{rows} rows, more than the {PLOT_MAX_ROWS} a run draws at its end; "
            f"`blocks plot {out}` draws them"
        )
    try:
        images = render_plots(results, plots)
    except PlotError as exc:
        return [], str(exc)
    except MemoryError:
        return [], "out of memory"
    written: list[str] = []
    try:
        for name, data in images:
            write_new(folder / name, data)
            written.append(name)
    except (OSError, MemoryError) as exc:
        for name in [*written, images[len(written)][0]]:
            (folder / name).unlink(missing_ok=True)
        return [], f"cannot write them: {_reason(exc)}"
    return written, None
