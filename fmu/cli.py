"""``blocks fmu``: FMU commands of the command line.

    blocks fmu export DIAGRAM BLOCK -o arm.fmu [--fmi-version 2.0|3.0] [--python]

``export`` builds block BLOCK of the diagram file DIAGRAM as a native
co-simulation FMU (compiled with the system's C compiler; see docs/fmu.md);
``--python`` exports any Python block through pythonfmu instead (Python hosts only).
Exit codes: 0 done, 2 a mistake in the command, the diagram or the block.

The main command line discovers this module through the entry-point group
``blocks.commands`` and calls :func:`add_parser`; the handler it registers
returns the exit code.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

EXIT_OK, EXIT_USAGE = 0, 2


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``fmu`` (with its subcommand ``export``) on ``subparsers``; returns its parser."""
    parser = subparsers.add_parser(
        "fmu",
        help="FMU co-simulation: export a block as an FMU",
        description="FMU commands: export a block of a diagram as a native FMU.",
    )
    commands = parser.add_subparsers(dest="fmu_command", metavar="COMMAND", required=True)
    export = commands.add_parser(
        "export",
        help="export a block of a diagram as a native FMI co-simulation FMU",
        description="Build block BLOCK of diagram file DIAGRAM as a native FMU.",
    )
    export.add_argument("diagram", help="the diagram file (YAML)")
    export.add_argument("block", help="the name of the block to export, e.g. arm")
    export.add_argument("-o", "--output", metavar="FILE", help="the FMU to write (BLOCK.fmu)")
    export.add_argument(
        "--fmi-version", choices=("2.0", "3.0"), default="2.0", help="FMI version (2.0)"
    )
    export.add_argument(
        "--python",
        action="store_true",
        help="export through pythonfmu (any Python block; runs only in hosts with Python "
        "and blocks installed)",
    )
    export.set_defaults(handler=run_export)
    return parser


def run_export(args: argparse.Namespace) -> int:
    """Handle ``blocks fmu export``; returns the exit code."""
    from blocks.cli.common import output_file
    from blocks.cli.main import UsageError
    from blocks.errors import BlocksError
    from fmu.export import export_fmu

    output = Path(args.output or f"{args.block}.fmu")
    try:
        from blocks.diagram_file import load_diagram
        from blocks.diagram_file.loader import shipped_hint

        if not Path(args.diagram).is_file():
            hint = shipped_hint(Path(args.diagram).name)
            raise _Usage(f"{args.diagram}: no such diagram file{hint}")
        output_file(output, "-o", make=False)

        diagram = load_diagram(args.diagram).diagram
        if args.python:
            from fmu.export.python_fmu import export_python_fmu

            if args.fmi_version != "2.0":
                raise _Usage("--python exports FMI 2.0 only (pythonfmu)")
            path = export_python_fmu(diagram, args.block, output)
        else:
            path = export_fmu(diagram, args.block, output, args.fmi_version)
    except (_Usage, UsageError, BlocksError, OSError) as exc:
        print(f"blocks fmu export: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    kind = "pythonfmu, needs a Python host" if args.python else "native"
    print(f"wrote {path} (FMI {args.fmi_version} co-simulation, {kind}, block {args.block!r})")
    return EXIT_OK


class _Usage(Exception):
    """A mistake in the command line itself."""
