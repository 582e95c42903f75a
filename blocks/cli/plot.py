"""``blocks plot``: redraw the plots of saved results (the plot spec is in metadata.json)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from blocks.cli.common import output_folder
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
    import json
    import zipfile

    from blocks.engine.results import Results
    from blocks.plotting import draw_plots

    folder = Path(args.results)
    hint = "give a folder written by `blocks run`"
    if not (folder / "results.npz").is_file():
        raise UsageError(f"{folder} holds no results.npz: {hint}")
    if not (folder / "metadata.json").is_file():
        raise UsageError(f"{folder} holds no metadata.json, where the plot spec is kept: {hint}")
    try:
        results = Results.load(folder)
    except json.JSONDecodeError as exc:
        raise UsageError(f"{folder}/metadata.json is not valid JSON ({exc})") from exc
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise UsageError(f"{folder}/results.npz is not a results file of `blocks run`") from exc
    plots = results.metadata.get("plots")
    if not plots:
        raise UsageError(f"{folder}/metadata.json has no plots: the diagram defines none")
    out = output_folder(Path(args.out), "--out") if args.out else folder
    for png in draw_plots(results, plots, out):
        print(f"wrote {png}")
    return EXIT_OK
