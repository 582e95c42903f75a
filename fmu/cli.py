"""``blocks fmu``: FMU commands of the command line.

    blocks fmu export DIAGRAM BLOCK -o arm.fmu [--fmi-version 2.0|3.0] [--python]
    blocks fmu export DIAGRAM SUBSYSTEM -o controller.fmu
    blocks fmu export DIAGRAM --blocks a,b,c -o part.fmu [--fmi-version 2.0|3.0]

``export`` builds block BLOCK (a subsystem with its declared interface, or the
sub-diagram of blocks a, b, c) of the diagram file DIAGRAM as a native
co-simulation FMU, generated as C from the
blocks' traced programs and compiled with the system's C compiler (see
docs/fmu.md); it prints the FMU's variables and the parameters that keep the
diagram's values, with why. ``--python`` exports any Python block through
pythonfmu instead (Python hosts only).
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
    export.add_argument(
        "block",
        nargs="?",
        help="the name of the block to export, e.g. arm, or of a subsystem (its inputs and "
        "outputs the FMU's), e.g. controller (or give --blocks)",
    )
    export.add_argument(
        "--blocks",
        metavar="A,B,C",
        help="export these blocks together as one FMU (a sub-diagram; variables block.port[i])",
    )
    export.add_argument(
        "--without",
        metavar="A,B",
        help="export every block but these (and the recorders) as one FMU",
    )
    export.add_argument("-o", "--output", metavar="FILE", help="the FMU to write (BLOCK.fmu)")
    export.add_argument(
        "--name",
        metavar="NAME",
        help="the FMU's model name and identifier, letters, digits and _ (default: the block, "
        "or DIAGRAM_part)",
    )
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
    from blocks.codegen.group import selected_names
    from blocks.errors import BlocksError
    from fmu.errors import FMUExportError

    try:
        from blocks.diagram_file import load_diagram
        from blocks.diagram_file.loader import shipped_hint

        if not Path(args.diagram).is_file():
            hint = shipped_hint(Path(args.diagram).name)
            raise _Usage(f"{args.diagram}: no such diagram file{hint}")
        if args.name is not None:
            _check_name(args.name)
        loaded = load_diagram(args.diagram)
        names = selected_names(loaded.diagram, args.block, args.blocks, args.without)
        output = Path(args.output or f"{args.name or names[0]}.fmu")
        output_file(output, "-o", make=False)
        if args.python:
            from fmu.export.python_fmu import export_python_fmu

            if (
                args.fmi_version != "2.0"
                or len(names) != 1
                or names[0] not in loaded.diagram.blocks
            ):
                raise _Usage("--python exports one block, as FMI 2.0 only (pythonfmu)")
            path = export_python_fmu(loaded.diagram, names[0], output)
            print(f"wrote {path} (FMI 2.0 co-simulation, pythonfmu, needs a Python host)")
            return EXIT_OK
        from fmu.export import interface, write_fmu

        try:
            found = interface(loaded.diagram, names, loaded.base_step, args.name)
            path = write_fmu(found, output, args.fmi_version)
        except FMUExportError as exc:  # said of the diagram file, or of the block's place in it
            exc.location = exc.location or loaded.locations.get(exc.block or "", args.diagram)
            raise
    except (_Usage, UsageError, BlocksError, OSError) as exc:
        print(f"blocks fmu export: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    group = found.plan.group
    if group.interface is not None:
        what = f"subsystem {group.interface.path!r} ({group.interface.label})"
    elif len(names) == 1:
        what = f"block {names[0]!r}"
    else:
        what = f"blocks {', '.join(names)}"
    print(
        f"wrote {path} (FMI {args.fmi_version} co-simulation, native, {what}, "
        f"communication step a multiple of {found.base_step!r} s)"
    )
    for causality in ("input", "output", "parameter"):
        rows = [v.name for v in found.variables if v.causality == causality]
        if rows:
            print(f"  {causality}s: {' '.join(rows)}")
    for (block, parameter), why in found.fixed.items():
        if why.startswith(("not a number", "it sets the sample time")):
            continue  # structure (widths, signs, methods, sample times), not a value to tune
        label = group.variable_name(block, parameter)
        print(f"  fixed at the diagram's value: {label} ({why})")
    return EXIT_OK


def _check_name(name: str) -> None:
    """Refuse a ``--name`` that cannot be an FMU's model identifier (before any work)."""
    from fmu.export import check_model_name

    try:
        check_model_name(name)
    except ValueError as exc:
        raise _Usage(f"--name: {exc}") from exc


class _Usage(Exception):
    """A mistake in the command line itself."""
