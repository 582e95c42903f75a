"""``blocks ssp``: SSP commands of the command line.

    blocks ssp export DIAGRAM -o figure1.ssp [--group NAME=a,b,c ...] [--fmi-version 2.0|3.0]
    blocks ssp check figure1.ssp
    blocks ssp inspect figure1.ssp

``export`` writes the diagram file DIAGRAM as an SSP 1.0 package, one FMU per
block (or per ``--group``); ``check`` reads a package and reports every SSP 1.0
mistake it has, ``FILE:MEMBER:LINE: message (SSP 1.0, section)``;
``inspect`` prints its components, connectors, connections and parameter
values. ``blocks run figure1.ssp`` runs a package. Exit codes: 0 done, 2 a
mistake in the command, the diagram or the package.

The main command line discovers this module through the entry-point group
``blocks.commands`` and calls :func:`add_parser`; each handler returns the exit code.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

EXIT_OK, EXIT_USAGE = 0, 2


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``ssp`` (subcommands ``export``, ``check``, ``inspect``); returns its parser."""
    parser = subparsers.add_parser(
        "ssp",
        help="SSP packages: export a diagram as one, check or inspect one",
        description="SSP 1.0 (System Structure and Parameterization) commands. "
        "`blocks run FILE.ssp` runs a package.",
    )
    commands = parser.add_subparsers(dest="ssp_command", metavar="COMMAND", required=True)
    export = commands.add_parser(
        "export",
        help="write a diagram as an SSP package, one FMU per block or group",
        description="Write diagram file DIAGRAM as an SSP 1.0 package: SystemStructure.ssd "
        "and one native co-simulation FMU per block (recorders excepted) in resources/; "
        "each subsystem a system nested in its level's.",
    )
    export.add_argument("diagram", help="the diagram file (YAML)")
    export.add_argument("-o", "--output", metavar="FILE", help="the package to write (NAME.ssp)")
    export.add_argument(
        "--group",
        action="append",
        metavar="NAME=a,b,c",
        default=[],
        help="make blocks a, b, c one component FMU called NAME (repeatable); a member may "
        "be a subsystem (all its blocks), all members written at one level of the diagram",
    )
    export.add_argument(
        "--fmi-version", choices=("2.0", "3.0"), default="2.0", help="FMI version (2.0)"
    )
    export.add_argument(
        "--duration", type=float, metavar="S", help="the default experiment's stop time"
    )
    export.set_defaults(handler=run_export)
    for name, text, handler in (
        ("check", "check a package against the SSP 1.0 rules", run_check),
        ("inspect", "print a package's components, connections and values", run_inspect),
    ):
        command = commands.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".")
        command.add_argument("package", help="the .ssp file")
        command.set_defaults(handler=handler)
    return parser


def parse_groups(items: list[str]) -> dict[str, list[str]]:
    """``["ctrl=a,b"]`` as ``{"ctrl": ["a", "b"]}``; ValueError for another shape."""
    groups: dict[str, list[str]] = {}
    for item in items:
        name, sep, members = item.partition("=")
        blocks = [m.strip() for m in members.split(",") if m.strip()]
        if not sep or not name.strip() or not blocks:
            raise ValueError(f"--group {item!r}: write NAME=block,block,...")
        if name.strip() in groups:
            raise ValueError(f"--group {name.strip()}: given twice")
        groups[name.strip()] = blocks
    return groups


def run_export(args: argparse.Namespace) -> int:
    """Handle ``blocks ssp export``; returns the exit code."""
    from blocks.cli.common import output_file
    from blocks.errors import BlocksError, DiagramError
    from fmu.ssp.writer import export_ssp

    source = Path(args.diagram)
    output = Path(args.output or f"{source.stem}.ssp")
    try:
        from blocks.diagram_file import load_diagram

        groups = parse_groups(args.group)
        output_file(output, "-o", make=False)
        loaded = load_diagram(source, duration=args.duration)
        if loaded.duration is None:
            raise ValueError(f"{source} gives no duration: add `duration:` or use --duration S")
        path = export_ssp(
            loaded.diagram,
            output,
            duration=loaded.duration,
            groups=groups,
            fmi_version=args.fmi_version,
        )
    except (ValueError, BlocksError, OSError) as exc:
        if isinstance(exc, DiagramError) and exc.location is None:
            exc.location = str(source)  # a mistake of this diagram file
        _report("export", exc)
        return EXIT_USAGE
    print(f"wrote {path} (SSP 1.0, FMI {args.fmi_version} co-simulation FMUs)")
    return EXIT_OK


def run_check(args: argparse.Namespace) -> int:
    """Handle ``blocks ssp check``: every mistake, or one line saying the package is valid."""
    from blocks.errors import BlocksError
    from fmu.ssp.to_diagram import load_diagram

    try:
        loaded = load_diagram(args.package)
    except BlocksError as exc:
        _report("check", exc)
        return EXIT_USAGE
    diagram = loaded.diagram
    components = len(diagram.blocks) - len(diagram.recorders())
    for warning in loaded.warnings:
        print(warning, file=sys.stderr)
    print(
        f"{args.package}: valid SSP 1.0; {components} components, "
        f"{len(_between(diagram))} connections between them, {len(loaded.recorded)} recorded "
        "signals"
    )
    return EXIT_OK


def run_inspect(args: argparse.Namespace) -> int:
    """Handle ``blocks ssp inspect``: the package as a reader sees it.

    Ports, wires and recorded signals are named as a run of the package names
    them (``component.port``, :mod:`fmu.ssp.to_diagram`; a component or a system
    nested in another by its path, ``controller.impedance``), each port with the
    SSP connectors it carries.
    """
    from blocks.errors import BlocksError
    from fmu.ssp.namespaces import DEFAULT_SSD
    from fmu.ssp.reader import read_package
    from fmu.ssp.to_diagram import Ports, recorded_signals

    try:
        read = read_package(args.package)
        structure = read.structure
        ports = Ports(structure)
        recorded = recorded_signals(structure, ports, read.package.where(DEFAULT_SSD))
        wires = ports.wires()
    except BlocksError as exc:
        _report("inspect", exc)
        return EXIT_USAGE
    print(f"{structure.name}: system {structure.system!r}")
    if structure.stop_time is not None:
        print(f"  default experiment: {structure.start_time or 0:g} s to {structure.stop_time:g} s")
    for path, _level in structure.levels()[1:]:
        print(f"  system {path} (nested)")
        for side, found in (("inputs", ports.inputs(path)), ("outputs", ports.outputs(path))):
            if found:
                print(f"    {side}: {'; '.join(_port(p, c) for p, c in found.items())}")
    for path, component in structure.all_components():
        print(f"  component {path} ({component.source})")
        by_port = {"inputs": ports.inputs(path), "outputs": ports.outputs(path)}
        for side, found in by_port.items():
            if found:
                print(f"    {side}: {'; '.join(_port(p, c) for p, c in found.items())}")
        carried = {c for connectors in by_port["inputs"].values() for c in connectors}
        loose = [
            c.name for c in component.connectors if c.kind == "input" and c.name not in carried
        ]
        if loose:
            print(f"    inputs not connected (at their start values): {', '.join(loose)}")
        kinds: dict[str, list[str]] = {}
        for connector in component.connectors:
            if connector.kind not in ("input", "output"):
                kinds.setdefault(connector.kind, []).append(connector.name)
        for kind, names in kinds.items():
            print(f"    {kind}s: {', '.join(names)}")
        if component.parameters:
            values = ", ".join(f"{p.name}={_value(p.value)}" for p in component.parameters)
            print(f"    values: {values}")
    count = sum(len(level.connections) for _, level in structure.levels())
    print(f"  connections ({count} connectors, {len(wires)} wires):")
    for source, target in wires:
        print(f"    {source} -> {target}")
    which = "" if structure.recorded is not None else " (no record annotation: every output)"
    print(f"  recorded{which}: {', '.join(recorded) or '(none)'}")
    return EXIT_OK


def _port(name: str, connectors: list[str]) -> str:
    """A port and, where they differ from its name, the connectors it carries."""
    return name if connectors == [name] else f"{name} ({', '.join(connectors)})"


def _between(diagram) -> list:
    recorders = set(diagram.recorders())
    return [c for c in diagram.connections if c.target.block not in recorders]


def _value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _report(command: str, exc: Exception) -> None:
    """Print a mistake as ``blocks`` does: ``FILE:MEMBER:LINE: message``, no traceback."""
    from blocks.cli.main import report_diagram_error
    from blocks.errors import DiagramError

    if isinstance(exc, DiagramError):
        report_diagram_error(exc)
    else:
        print(f"blocks ssp {command}: error: {exc}", file=sys.stderr)
