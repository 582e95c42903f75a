"""``blocks check``: load a diagram file and report every mistake, without running it.

Nothing of the diagram runs: ``module:function`` references are checked as
text and their modules looked up, never imported (the output lists them).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from blocks.cli.common import add_diagram_argument, parse_sets, unresolved_note
from blocks.cli.main import EXIT_OK


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "check",
        help="validate a diagram file without running it",
        description="Check a diagram file: YAML, schema, block types and parameters, "
        "connections and widths, unconnected inputs, algebraic loops, sample times. "
        "Every mistake is printed as FILE:LINE:COLUMN: message; the exit code is 2 if any. "
        "No code of the diagram runs: module:function references are checked, not imported.",
    )
    add_diagram_argument(parser)
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.diagram_file import load_diagram
    from blocks.diagram_file.subsystems import is_subsystem_file, load_subsystem

    if is_subsystem_file(args.diagram):  # its defaults, or --set NAME=VALUE for its parameters
        sub = load_subsystem(args.diagram, parameters=parse_sets(args.set), resolve_code=False)
        ports = [f"{p.name} [{p.width}]" for p in sub.input_ports]
        outputs = [f"{p.name} [{p.width}]" for p in sub.output_ports]
        print(
            f"{args.diagram}: ok (a subsystem of {len(sub.diagram.blocks)} blocks; inputs "
            f"{', '.join(ports) or '(none)'}; outputs {', '.join(outputs) or '(none)'})"
        )
        return EXIT_OK
    loaded = load_diagram(args.diagram, overrides=parse_sets(args.set), resolve_code=False)
    for warning in loaded.warnings:
        print(warning, file=sys.stderr)
    d = loaded.diagram
    blocks = len(d.blocks) - (1 if loaded.recorded else 0)
    step = f"{loaded.base_step:g} s" if loaded.base_step else "from the sample times"
    duration = f"{loaded.duration:g} s" if loaded.duration else "not given"
    print(
        f"{args.diagram}: ok ({blocks} blocks, {len(d.connections) - len(loaded.recorded)} "
        f"connections, {len(loaded.recorded)} recorded signals, {len(loaded.plots)} plots; "
        f"base step {step}, duration {duration})"
    )
    note = unresolved_note(loaded.unresolved)
    if note:
        print(note)
    return EXIT_OK
