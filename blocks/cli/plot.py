"""``blocks plot``: redraw the plots of saved results (the plot spec is in metadata.json)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from blocks.cli.main import EXIT_OK, UsageError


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
    from blocks.engine.results import Results
    from blocks.plotting import draw_plots

    folder = Path(args.results)
    if not (folder / "results.npz").is_file():
        raise UsageError(f"{folder} holds no results.npz: give a folder written by `blocks run`")
    try:
        results = Results.load(folder)
    except (OSError, ValueError) as exc:
        raise UsageError(f"cannot read the results in {folder}: {exc}") from exc
    plots = results.metadata.get("plots")
    if not plots:
        raise UsageError(f"{folder}/metadata.json has no plots: the diagram defines none")
    for png in draw_plots(results, plots, Path(args.out) if args.out else folder):
        print(f"wrote {png}")
    return EXIT_OK
