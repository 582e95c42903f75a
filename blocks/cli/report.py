"""``blocks report``: one self-contained HTML page of a results folder (:mod:`blocks.report`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from blocks.cli.common import output_file, results_folder, write_output
from blocks.cli.main import EXIT_OK, UsageError

_HINT = "give a folder written by `blocks run`"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "report",
        help="write one HTML page to look at a run: drawing, signals, figures, metadata",
        description="Write a self-contained HTML file of a results folder: the diagram's "
        "drawing, where a click on a block or a wire plots its recorded signals (zoom, "
        "hover values), the run's figures and its metadata. It loads nothing from the "
        "network and needs no server.",
    )
    parser.add_argument("results", help="the results folder (written by `blocks run`)")
    parser.add_argument(
        "--out", metavar="FILE", help="where to write the page (default: RESULTS/report.html)"
    )
    parser.add_argument(
        "--figures",
        action="append",
        metavar="PATH",
        help="more PNG figures to show, a file or a folder of them (e.g. `blocks analyze "
        "--out`'s); repeatable",
    )
    parser.add_argument(
        "--max-points",
        type=int,
        metavar="N",
        help="most rows kept per signal; longer ones keep every k-th row (default 200000)",
    )
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.engine.results import UntrustedFileError
    from blocks.report import MAX_POINTS, REPORT_FILE, PlotlyMissingError, report_html

    folder = results_folder(args.results, _HINT)
    for extra in args.figures or []:
        if not Path(extra).exists():
            raise UsageError(f"--figures {extra}: no such file or folder")
    if args.max_points is not None and args.max_points < 2:
        raise UsageError(f"--max-points {args.max_points}: give at least 2")
    target = output_file(Path(args.out) if args.out else folder / REPORT_FILE, "--out")
    try:
        page = report_html(
            folder, extra_figures=args.figures or [], max_points=args.max_points or MAX_POINTS
        )
    except (PlotlyMissingError, UntrustedFileError) as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"{folder}: cannot read it: {exc}") from None
    written = write_output(target, page.encode("utf-8"), "--out")
    print(f"wrote {written} ({written.stat().st_size / 2**20:.1f} MB)")
    return EXIT_OK
