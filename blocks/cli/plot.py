"""``blocks plot``: redraw the plots of saved results (the plot spec is in metadata.json).

A results folder may come from anywhere, so nothing in it is trusted: only its
regular files are read (no link followed, no device or FIFO opened), within
caps, the plot spec is checked for shape, and the PNGs get names this program
makes, written only into the results folder or ``--out``.
Redrawn into the results folder itself, the plots replace the old ones with the
folder swapped whole, as ``blocks run`` writes it.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from blocks.cli.common import output_folder
from blocks.cli.main import EXIT_OK, UsageError

_HINT = "give a folder written by `blocks run`"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "plot",
        help="redraw the plots of saved results",
        description="Redraw the plots of a results folder written by `blocks run`, from the "
        "plot spec that its metadata.json keeps.",
    )
    parser.add_argument("results", help="the results folder")
    parser.add_argument("--out", metavar="DIR", help="where to write the PNGs (default: RESULTS)")
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.engine.results import (
        RUN_FILES,
        ResultsFolderError,
        UntrustedFileError,
        is_rows_file,
        link_run_files,
        replacing,
        write_new,
    )
    from blocks.engine.untrusted_files import UntrustedFolder

    folder = Path(args.results)
    try:
        with UntrustedFolder(folder) as given:
            names = given.names()
            if "results.npz" not in names and not any(map(is_rows_file, names)):
                raise UsageError(f"{folder} holds no results.npz nor rows files: {_HINT}")
            if "metadata.json" not in names:
                raise UsageError(
                    f"{folder} holds no metadata.json, where the plot spec is kept: {_HINT}"
                )
            # What is carried over into the redrawn folder must be files, as what is read.
            given.check_files(n for n in names if n in RUN_FILES or is_rows_file(n))
    except UntrustedFileError as exc:
        raise UsageError(f"{exc}; {_HINT}") from None
    if args.out:
        out = output_folder(Path(args.out), "--out")
        written = _write(out, _render(*_read(folder, folder)))
    else:
        try:
            with replacing(folder) as staging:
                link_run_files(folder, staging)
                results, plots = _read(staging, folder)
                images = _render(results, plots)
                for name, data in images:
                    write_new(staging / name, data)
            written = [folder / name for name, _ in images]
        except ResultsFolderError:  # the current folder, or one holding other files
            written = _write(folder, _render(*_read(folder, folder)))
    for png in written:
        print(f"wrote {png}")
    return EXIT_OK


def _read(folder: Path, shown: Path) -> tuple[Any, list[dict[str, Any]]]:
    """The results in ``folder`` and their checked plot spec; UsageError naming ``shown``."""
    from blocks.engine.results import Results, ResultsFileError
    from blocks.plotting import PlotSpecError, check_plots

    def named(exc: Exception) -> str:
        return str(exc).replace(str(folder), str(shown))

    try:
        results = Results.load(folder)
    except ResultsFileError as exc:
        raise UsageError(named(exc)) from None
    except OSError as exc:
        raise UsageError(f"{shown}: cannot read the results: {exc.strerror}") from None
    plots = results.metadata.get("plots")
    if not plots:
        raise UsageError(f"{shown}/metadata.json has no plots: the diagram defines none")
    try:
        check_plots(plots)
    except PlotSpecError as exc:
        raise UsageError(f"{shown}/metadata.json: {exc}") from None
    return results, plots


def _render(results: Any, plots: list[dict[str, Any]]) -> list[tuple[str, bytes]]:
    from blocks.plotting import PlotError, render_plots

    try:
        return render_plots(results, plots)
    except PlotError as exc:
        raise UsageError(f"the plots cannot be drawn: {exc}") from None


def _write(folder: Path, images: list[tuple[str, bytes]]) -> list[Path]:
    """Write each PNG into ``folder`` (atomically, one by one); UsageError if the system refuses."""
    from blocks.engine.results import write_atomic

    try:
        return [write_atomic(folder / name, data) for name, data in images]
    except OSError as exc:
        raise UsageError(f"cannot write the plots into {folder}/: {exc.strerror}") from None
