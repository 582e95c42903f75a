"""``blocks codegen`` and ``blocks sil``: standalone C for a part of a diagram, checked in the loop.

    blocks codegen DIAGRAM BLOCK -o DIR [--name NAME] [--float]
    blocks codegen DIAGRAM --blocks a,b,c | --without x -o DIR
    blocks sil DIAGRAM BLOCK | --blocks a,b,c | --without x [--duration S] [--float]

``codegen`` writes ``NAME.h``, ``NAME.c``, ``example_main.c``, ``Makefile`` and
``CMakeLists.txt`` into DIR (see docs/codegen.md). ``sil`` generates the same
code, compiles it with the system's C compiler, runs it on the inputs the part
saw in a simulation of the whole diagram and compares every output.
Exit codes: 0 done (sil: every output bit-equal in double, or the run complete in
float), 1 sil found a difference or the C stopped, 2 a mistake in the command or
the diagram, or a part that cannot be generated (naming the block).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from blocks.cli.common import add_diagram_argument, parse_sets
from blocks.cli.main import EXIT_OK, EXIT_RUN_FAILED, UsageError


def _part_arguments(parser: argparse.ArgumentParser) -> None:
    add_diagram_argument(parser)
    parser.add_argument("block", nargs="?", help="the block to generate (or give --blocks)")
    parser.add_argument("--blocks", metavar="A,B,C", help="these blocks together, as one part")
    parser.add_argument(
        "--without", metavar="A,B", help="every block but these (and the recorders), as one part"
    )
    parser.add_argument(
        "--name",
        metavar="NAME",
        help="the prefix of every C name and the file names (default: the block, or "
        "DIAGRAM_part); a C identifier",
    )
    parser.add_argument(
        "--float", action="store_true", help="single precision (float) instead of double"
    )


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``codegen`` and ``sil`` on ``subparsers``; returns the codegen parser."""
    parser = subparsers.add_parser(
        "codegen",
        help="generate standalone C99 for a block or a part of a diagram",
        description="Write C99 sources and one header for a block, or a part of a diagram, "
        "from the blocks' traced programs: NAME_init, NAME_step (one base tick), typed "
        "inputs, outputs, parameters and states; no allocation, no I/O, no global state.",
    )
    _part_arguments(parser)
    parser.add_argument("-o", "--output", metavar="DIR", required=True, help="the folder to write")
    parser.set_defaults(handler=run_codegen)
    sil = subparsers.add_parser(
        "sil",
        help="software in the loop: the generated C against a simulation of the diagram",
        description="Generate the part's C, compile it with the system's C compiler "
        "(-std=c99 -O2 -ffp-contract=off), run it on the inputs the part saw in a simulation "
        "of the whole diagram and compare every output; report the time per step and the "
        "footprint.",
    )
    _part_arguments(sil)
    sil.add_argument(
        "--duration", type=float, metavar="S", help="seconds to simulate (the diagram's)"
    )
    sil.add_argument("--compiler", metavar="CC", help="the C compiler ($CC, else cc)")
    sil.add_argument(
        "--keep", metavar="DIR", help="keep the generated code and the CSV files in DIR"
    )
    sil.set_defaults(handler=run_sil)
    return parser


def _load(args: argparse.Namespace):
    from blocks.codegen.errors import CodegenError
    from blocks.codegen.group import selected_names
    from blocks.diagram_file import load_diagram
    from blocks.diagram_file.loader import shipped_hint

    if not Path(args.diagram).is_file():
        raise UsageError(
            f"{args.diagram}: no such diagram file{shipped_hint(Path(args.diagram).name)}"
        )
    loaded = load_diagram(args.diagram, overrides=parse_sets(args.set) or None)
    try:
        names = selected_names(loaded.diagram, args.block, args.blocks, args.without)
    except CodegenError as exc:
        raise UsageError(str(exc)) from None
    return loaded, names


def _located(exc: Exception, loaded: Any) -> Exception:
    """A codegen error said at the block's place in the diagram file (or of the file)."""
    exc.location = exc.location or loaded.locations.get(exc.block or "", loaded.path)
    return exc


def run_codegen(args: argparse.Namespace) -> int:
    """Handle ``blocks codegen``; returns the exit code."""
    from blocks.cli.common import output_folder
    from blocks.codegen.errors import CodegenError
    from blocks.codegen.generate import generate_part, write_part

    loaded, names = _load(args)
    folder = output_folder(Path(args.output), "-o")
    try:
        part = generate_part(
            loaded.diagram,
            names,
            name=args.name,
            base_step=loaded.base_step,
            precision="float" if args.float else "double",
        )
    except CodegenError as exc:
        raise _located(exc, loaded) from None
    try:
        written = write_part(part, folder)
    except OSError as exc:
        raise UsageError(f"-o {folder}: cannot write it: {exc.strerror}") from None
    what = f"block {names[0]!r}" if len(names) == 1 else f"{len(names)} blocks"
    print(f"wrote {', '.join(p.name for p in written)} into {folder} ({what}, {part.precision})")
    for title, members in (
        ("inputs", part.members.inputs),
        ("outputs", part.members.outputs),
        ("parameters", part.members.parameters),
        ("states", part.members.states),
    ):
        if members:
            print(f"  {title}: {' '.join(m.name for m in members)}")
    for label, why in part.members.fixed:
        print(f"  fixed at the diagram's value: {label} ({why})")
    ops = part.operations
    print(
        f"  one step = {part.base_step!r} s; operations per step {ops.mean:.0f} (most {ops.most}); "
        f"constant tables {part.constant_bytes} B; `blocks sil` measures sizeof({part.name}_t)"
    )
    return EXIT_OK


def run_sil(args: argparse.Namespace) -> int:
    """Handle ``blocks sil``; returns the exit code."""
    from blocks.codegen.errors import CodegenError, SilError
    from blocks.codegen.sil import check_part

    loaded, names = _load(args)
    if args.duration is not None and not args.duration >= 0:
        raise UsageError(f"--duration {args.duration}: give a duration >= 0 s")
    try:
        report = check_part(
            loaded.diagram,
            names,
            name=args.name,
            base_step=loaded.base_step,
            precision="float" if args.float else "double",
            duration=args.duration if args.duration is not None else loaded.duration,
            folder=args.keep,
            compiler=args.compiler,
        )
    except CodegenError as exc:
        raise _located(exc, loaded) from None
    except SilError as exc:
        raise UsageError(str(exc)) from None
    print("\n".join(report.lines()))
    complete = report.steps_run == report.steps_simulated and report.status is None
    ok = report.bit_equal if report.precision == "double" else complete
    return EXIT_OK if ok else EXIT_RUN_FAILED
