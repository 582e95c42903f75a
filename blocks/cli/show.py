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
from blocks.cli.main import EXIT_OK, UsageError
from blocks.errors import DiagramError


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
    parser.add_argument(
        "--expand",
        metavar="NAME",
        action="append",
        default=[],
        help="draw the subsystem NAME opened, its blocks in place of its box (a scoped name, "
        "controller or a.b; repeatable); by default the top level is drawn, each subsystem "
        "a box",
    )
    parser.add_argument(
        "--depth",
        metavar="N",
        type=_depth,
        default=0,
        help="draw every subsystem up to N levels deep opened (1: those of the top level; "
        "default 0)",
    )
    parser.set_defaults(handler=handle)
    return parser


def _depth(text: str) -> int:
    """``--depth``'s value: a whole number, 0 or more."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number, 0 or more, got {text!r}")
    return value


def handle(args: argparse.Namespace) -> int:
    from blocks.diagram_file import load_diagram
    from blocks.diagram_file.drawing import draw
    from blocks.diagram_file.views import drawn_diagram
    from blocks.engine.backend import SCALAR
    from blocks.engine.schedule import compile_plan

    loaded = load_diagram(args.diagram, overrides=parse_sets(args.set), resolve_code=False)
    for warning in loaded.warnings:
        print(warning, file=sys.stderr)
    diagram = loaded.diagram
    try:
        drawn = drawn_diagram(diagram, args.expand, args.depth)
    except DiagramError as exc:
        raise UsageError(str(exc)) from exc
    plan = compile_plan(diagram, SCALAR, loaded.base_step)
    target = Path(args.svg) if args.svg else Path(f"{Path(args.diagram).stem}.svg")
    if not args.no_svg:
        output_file(target, "--svg")
    drawing = draw(drawn)
    print(describe_diagram(diagram, plan, loaded.locations, drawing.crossings, drawn))
    note = unresolved_note(loaded.unresolved)
    if note:
        print(note)
    if not args.no_svg:
        write_output(target, drawing.svg.encode(), "--svg")
        print(f"wrote {target}")
    return EXIT_OK


def describe_diagram(
    diagram: Any,
    plan: Any,
    locations: dict[str, str],
    crossings: int | None = None,
    drawn: Any = None,
) -> str:
    """The text report of ``blocks show``: every block, the execution order, the tree of
    subsystems, and how many wires cross in the drawing (``crossings``; counted on the
    drawing of ``diagram`` if not given, ``drawn`` the diagram the drawing shows)."""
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
    if diagram.hierarchy is not None:
        lines.append("")
        lines += hierarchy_tree(diagram.hierarchy, locations)
    count = wire_crossings(diagram) if crossings is None else crossings
    lines.append(f"drawing: {count} wire crossings{_drawn_note(diagram, drawn)}")
    return "\n".join(lines)


def hierarchy_tree(hierarchy: Any, locations: dict[str, str]) -> list[str]:
    """The subsystems of a flat diagram's ``hierarchy`` as a tree: each instance with its
    type, its blocks and its interface, where it is written."""
    lines = [f"subsystems of {hierarchy.diagram.name}:"]

    def walk(node: Any, indent: str) -> None:
        children = list(node.children.values())
        for i, child in enumerate(children):
            last = i == len(children) - 1
            count = len(child.all_blocks())
            where = locations.get(child.path, "")
            lines.append(
                f"{indent}{'└── ' if last else '├── '}{child.path}: {child.label}, "
                f"{count} block{'s' if count != 1 else ''}" + (f"   [{where}]" if where else "")
            )
            more = indent + ("    " if last else "│   ")
            inputs = ", ".join(_port_text(p) for p in child.inputs.values())
            outputs = ", ".join(_port_text(p) for p in child.outputs.values())
            lines.append(f"{more}{'│   ' if child.children else '    '}in: {inputs or '-'}")
            lines.append(f"{more}{'│   ' if child.children else '    '}out: {outputs or '-'}")
            walk(child, more)

    walk(hierarchy, "")
    return lines


def _port_text(port: Any) -> str:
    unit = f" {port.unit}" if port.unit else ""
    return f"{port.name} [{port.width}]{unit}"


def _drawn_note(diagram: Any, drawn: Any) -> str:
    """What the drawing shows of a diagram with subsystems."""
    if diagram.hierarchy is None:
        return ""
    if drawn is None:
        return " (the top level, each subsystem a box)"
    boxes = [n for n, b in drawn.blocks.items() if b.type_name == "subsystem"]
    if not boxes:
        return " (every subsystem opened)"
    if len(boxes) == len(diagram.hierarchy.children) and all("." not in n for n in boxes):
        return " (the top level, each subsystem a box: --expand NAME or --depth N opens them)"
    return f" (subsystems drawn as boxes: {', '.join(boxes)})"
