"""``blocks show``: a diagram's blocks, ports, widths, sample times, execution order, and an SVG."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from blocks.cli.common import (
    add_diagram_argument,
    output_file,
    parse_sets,
    unresolved_note,
    write_output,
)
from blocks.cli.main import EXIT_OK


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "show",
        help="print a diagram's blocks, ports and schedule; draw it as SVG",
        description="Print every block with its type, ports (width, driver), sample time "
        "and feedthrough, then the execution order; write a drawing of the diagram as SVG. "
        "No code of the diagram runs: module:function references are not imported.",
    )
    add_diagram_argument(parser)
    parser.add_argument(
        "--svg", metavar="FILE", help="where to write the drawing (default: NAME.svg here)"
    )
    parser.add_argument("--no-svg", action="store_true", help="do not write the drawing")
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.diagram_file import load_diagram
    from blocks.diagram_file.drawing import diagram_svg
    from blocks.engine.backend import SCALAR
    from blocks.engine.schedule import compile_plan

    loaded = load_diagram(args.diagram, overrides=parse_sets(args.set), resolve_code=False)
    for warning in loaded.warnings:
        print(warning, file=sys.stderr)
    diagram = loaded.diagram
    plan = compile_plan(diagram, SCALAR, loaded.base_step)
    target = Path(args.svg) if args.svg else Path(f"{Path(args.diagram).stem}.svg")
    if not args.no_svg:
        output_file(target, "--svg")
    print(describe_diagram(diagram, plan, loaded.locations))
    note = unresolved_note(loaded.unresolved)
    if note:
        print(note)
    if not args.no_svg:
        write_output(target, diagram_svg(diagram).encode(), "--svg")
        print(f"wrote {target}")
    return EXIT_OK


def describe_diagram(diagram: Any, plan: Any, locations: dict[str, str]) -> str:
    """The text report of ``blocks show``."""
    from blocks.diagram_file.drawing import wire_crossings
    from blocks.engine.continuous import continuous_part
    from blocks.engine.diagram import Endpoint

    part = continuous_part(plan)
    between_ticks = {s.name for s in part.minor} if part is not None else set()
    lines = [
        f"diagram {diagram.name}: base step {plan.base_step:g} s, "
        f"hyperperiod {plan.hyperperiod} ticks"
    ]
    for name, block in diagram.blocks.items():
        slot = plan.slots[name]
        if block.is_continuous:
            n, m = block.continuous_states, block.zero_crossing_count
            rate = f"continuous ({n} integrated state{'s' if n != 1 else ''}"
            rate += f", {m} zero crossing{'s' if m != 1 else ''})" if m else ")"
        elif block.sample_time is None:
            rate = "every tick"
            if name in between_ticks:
                rate += " and at the solver's steps between ticks (it feeds continuous blocks)"
        else:
            rate = f"every {slot.period} ticks ({block.sample_time.period:g} s)"
            if slot.offset:
                rate += f", offset {slot.offset} ticks"
        where = locations.get(name, "")
        lines.append("")
        lines.append(
            f"{name}: {block.type_name or type(block).__name__}, {rate}"
            + (f"   [{where}]" if where else "")
        )
        for port in block.input_ports:
            driver = diagram.driver(Endpoint(name, port.name))
            unit = f" {port.unit}" if port.unit else ""
            lines.append(f"  in  {port.name} [{port.width}]{unit} <- {driver or '(unconnected)'}")
        for port in block.output_ports:
            deps = sorted(block.feedthrough_map.get(port.name, ()))
            through = f"  (direct from {', '.join(deps)})" if deps else ""
            unit = f" {port.unit}" if port.unit else ""
            lines.append(f"  out {port.name} [{port.width}]{unit}{through}")
    lines.append("")
    # at each tick: every output in this order, then the recorders (docs/engine.md)
    outputs = [n for n in plan.order if n not in plan.recorders]
    then = f", then {', '.join(plan.recorders)}" if plan.recorders else ""
    lines.append("execution order: " + " -> ".join(outputs) + then)
    lines.append(f"drawing: {wire_crossings(diagram)} wire crossings")
    return "\n".join(lines)
