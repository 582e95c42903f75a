"""``blocks run``: simulate a diagram file and write its results and plots."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from blocks.cli.common import add_diagram_argument, output_folder, parse_sets, shipped_diagram
from blocks.cli.main import EXIT_INTERRUPTED, EXIT_OK, EXIT_RUN_FAILED, UsageError


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "run",
        help="simulate a diagram; write results (npz, csv, metadata.json) and plots",
        description="Simulate a diagram file and write DIR/results.npz, results.csv, "
        "metadata.json, a copy of the diagram and its plots as PNG. Without a diagram, "
        "run the shipped Figure 1 diagram. Ctrl-C stops the run and keeps what was computed.",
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
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.cli.progress import ProgressBar
    from blocks.diagram_file import load_diagram
    from blocks.engine.profiling import attach_profiler
    from blocks.engine.results import write_atomic
    from blocks.engine.simulator import Simulator
    from blocks.errors import SimulationError

    path = Path(args.diagram) if args.diagram else shipped_diagram()
    loaded = load_diagram(path, overrides=parse_sets(args.set), duration=args.duration)
    for warning in loaded.warnings:
        print(warning, file=sys.stderr)
    if loaded.duration is None:
        raise UsageError(f"{path} gives no duration: add `duration:` or use --duration S")
    if not loaded.recorded:
        print(f"blocks run: note: {path} records no signals", file=sys.stderr)
    out = output_folder(Path(args.out), "--out")
    if args.profile:  # the fused fast path inlines blocks: profile the interpreted loop
        simulator = Simulator(loaded.diagram, base_step=loaded.base_step, fused=False)
    else:
        simulator = Simulator(loaded.diagram, base_step=loaded.base_step)
    profiler = attach_profiler(simulator) if args.profile else None
    progress = ProgressBar(loaded.duration)
    failure: SimulationError | None = None
    try:
        results = simulator.run(loaded.duration, progress=progress, metadata=loaded.metadata())
    except SimulationError as exc:
        failure = exc
        results = exc.results
    finally:
        progress.finish()

    if results is not None:
        try:
            results.save(out)
            write_atomic(out / "diagram.yaml", path.read_bytes())
        except OSError as exc:
            print(f"blocks run: cannot write the results into {out}/: {exc}", file=sys.stderr)
            return EXIT_RUN_FAILED
        if not args.no_plots and loaded.plots:
            _draw(results, loaded.plots, out)
    rows = len(results.t) if results is not None else 0
    wall = results.metadata.get("wall_time_s", 0.0) if results is not None else 0.0
    if failure is not None:
        print(f"blocks run: {failure}", file=sys.stderr)
        print(
            f"blocks run: the results up to the failure ({rows} rows) are in {out}/",
            file=sys.stderr,
        )
        return EXIT_RUN_FAILED
    if profiler is not None:
        print(profiler.table(wall))
    status = results.status
    reached = results.t[-1] if status == "interrupted" and rows else loaded.duration
    print(
        f"{loaded.diagram.name}: {status}, {reached:g} s simulated in {wall:.2f} s; "
        f"{rows} rows of {len(results.signals)} signals in {out}/"
    )
    return EXIT_INTERRUPTED if status == "interrupted" else EXIT_OK


def _draw(results: Any, plots: list, out: Path) -> None:
    from blocks.plotting import PlotError, draw_plots

    try:
        for png in draw_plots(results, plots, out):
            print(f"wrote {png}")
    except PlotError as exc:
        print(f"blocks run: plots not drawn: {exc}", file=sys.stderr)
