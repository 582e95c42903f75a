"""``blocks export``: write a saved run in another format, on demand: its CSV, for any length.

``blocks run`` writes results.csv only up to a size, so that the save of a long
run (or of a stopped one) stays short; this command writes it from the folder's
arrays whatever their length, a chunk of rows at a time. Into the results folder
itself it is added by swapping the folder whole, as a run writes it; elsewhere
(``--out FILE``, ``-`` for stdout) it is written beside its place and renamed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from blocks.cli.common import output_file, results_folder
from blocks.cli.main import EXIT_OK, UsageError

_HINT = "give a folder written by `blocks run`"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "export",
        help="write saved results as CSV, for a run of any length",
        description="Write the signals of a results folder on its main time base as CSV "
        "(columns t, block.port[i], ...), as `blocks run` writes results.csv for runs short "
        "enough; a chunk of rows at a time, so any length fits in memory.",
    )
    parser.add_argument("results", help="the results folder (written by `blocks run`)")
    kind = parser.add_mutually_exclusive_group(required=True)
    kind.add_argument("--csv", action="store_true", help="write CSV")
    parser.add_argument(
        "--out",
        metavar="FILE",
        help="where to write it; - for stdout (default: RESULTS/results.csv, put into the "
        "folder by replacing it whole)",
    )
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.cli.progress import run_stoppably

    folder = results_folder(args.results, _HINT)
    # SIGTERM as Ctrl-C: the half-written file is removed, the folder left as it was.
    return run_stoppably("export", lambda stop: _export(folder, args.out))


def _export(folder: Path, out: str | None) -> int:
    if out == "-":
        _write_csv(_load(folder, folder), sys.stdout)
        return EXIT_OK
    if out:
        written = _export_to_file(folder, output_file(Path(out), "--out"))
    else:
        written = _export_into(folder)
    print(f"wrote {written} ({written.stat().st_size / 1e6:.1f} MB)")
    return EXIT_OK


def _export_to_file(folder: Path, target: Path) -> Path:
    from blocks.engine.results import writing_atomically

    results = _load(folder, folder)
    try:
        with writing_atomically(target) as stream:
            _write_csv(results, stream)
    except OSError as exc:
        raise UsageError(f"--out {target}: cannot write it: {exc.strerror}") from None
    return target


def _export_into(folder: Path) -> Path:
    """Add results.csv to ``folder``: a staging folder with the run's files linked, swapped in."""
    from blocks.engine.results import (
        ResultsFolderError,
        link_run_files,
        replacing,
        writing_atomically,
    )

    try:
        with replacing(folder) as staging:
            link_run_files(folder, staging, plots=True)  # a results.csv is replaced, not written
            with writing_atomically(staging / "results.csv") as stream:
                _write_csv(_load(staging, folder), stream)
    except ResultsFolderError as exc:
        raise UsageError(f"{exc}; give --out FILE") from None
    except OSError as exc:
        raise UsageError(f"{folder}: cannot write results.csv into it: {exc.strerror}") from None
    return folder / "results.csv"


def _load(folder: Path, shown: Path) -> Any:
    """The results in ``folder``; UsageError naming ``shown`` for a folder that is not one."""
    from blocks.engine.results import Results, ResultsFileError

    try:
        return Results.load(folder)
    except ResultsFileError as exc:
        raise UsageError(str(exc).replace(str(folder), str(shown))) from None
    except OSError as exc:
        raise UsageError(f"{shown}: cannot read the results: {exc.strerror}") from None


def _write_csv(results: Any, stream: Any) -> None:
    """The results' CSV into ``stream``, with a progress bar on stderr for a long one."""
    from blocks.cli.progress import ProgressBar
    from blocks.engine.results import write_csv_rows

    bar = ProgressBar(float(results.t[-1]) if len(results.t) else 0.0)
    write_csv_rows(stream, results.t, results.signals, results.times, results.members, bar)
    bar.finish()
