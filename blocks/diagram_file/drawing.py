"""An SVG picture of a diagram: blocks as boxes in layers, wires as orthogonal arrows.

The layout is a layered (Sugiyama) one, written in pure Python
(:mod:`blocks.diagram_file.layout`, which says why not graphviz and how the
crossings are reduced): layers follow the signal flow, feedback wires (through a
state) are reversed for the layering. The wires are routed by
:mod:`blocks.diagram_file.routing`: out of an output port rightwards, into an
input port from the left, vertical runs only in the gaps between layers and each
on its own track, feedback wires along their own lanes below all boxes; no wire
passes through a box and no two wires share a segment, but the wires of one
output port, which are one tree: they run together from the port (through the
layers, on one slot) to where they branch, and a dot marks each branch point.
:func:`draw` routes several layouts and keeps the one whose wires cross least.

Input ports are on a box's left edge, outputs on its right; a sum's inputs show
their signs. The recorder is left out. All text is XML-escaped. Boxes are
``rect.block`` (``data-block``; a subsystem's ``rect.block.subsystem`` with its type in
``data-type``, an interface port drawn inside its subsystem ``rect.block.terminal``),
ports ``circle[data-port]``, wires ``path.wire``
(``data-source``, ``data-target``, one path per wire even where it shares its
trunk), branch points ``circle.junction`` (``data-source``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable
from dataclasses import dataclass, fields
from xml.sax.saxutils import escape, quoteattr

from blocks.diagram_file.layout import Edge, greedy_order, layered_layout, layering
from blocks.diagram_file.routing import (
    LANE,
    MIN_GAP,
    TRACK,
    Hop,
    Step,
    Tracks,
    assign_tracks,
    crossings,
    route,
)
from blocks.diagram_file.views import InterfaceTerminal, drawn_diagram
from blocks.engine.diagram import Connection, Diagram
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import feedthrough_order
from blocks.engine.subsystem import Subsystem

BOX_W, PORT_GAP, HEAD, CHAR_W = 150, 18, 38, 6.2
MARGIN = 30

Box = tuple[float, float, float, float]


@dataclass
class RoutedLayout:
    """A diagram laid out and its wires routed, before the SVG is written.

    ``wires[i]`` is drawn as ``polylines[i]``, from the source port to the target port.
    """

    names: list[str]
    boxes: dict[str, Box]
    wires: list[Connection]
    polylines: list[list[tuple[float, float]]]
    feedback: set[int]
    width: float
    height: float
    crossings: int  # the points where two nets cross (see :func:`routing.crossings`)


@dataclass
class Drawing(RoutedLayout):
    """A routed layout with its SVG document."""

    svg: str


def diagram_svg(diagram: Diagram, expand: Iterable[str] = (), depth: int = 0) -> str:
    """The SVG document of ``diagram``: with subsystems, its top level, the subsystems
    boxes but those ``expand`` names and those at most ``depth`` levels deep, drawn in
    place (:func:`~blocks.diagram_file.views.drawn_diagram`)."""
    return draw(drawn_diagram(diagram, expand, depth)).svg


def wire_crossings(diagram: Diagram, expand: Iterable[str] = (), depth: int = 0) -> int:
    """How many times two wires cross in the drawing of ``diagram`` (``blocks show`` says),
    drawn as :func:`diagram_svg` draws it."""
    return draw(drawn_diagram(diagram, expand, depth)).crossings


RESTARTS = 4  # shuffled starts of the crossing reduction for each of the two best layouts
SEARCH = 40  # rounds of the iterated local search in each of those starts
RESTART_LIMIT = 60  # diagrams with more blocks are drawn from the order as written only


def draw(diagram: Diagram) -> Drawing:
    """Lay out and route ``diagram``: the boxes, the wires, and the SVG document.

    Several layouts are routed and the one whose wires cross least is kept (the
    first of equals, so the drawing is always the same). The feedback wires are
    chosen up to three ways: those against the execution order (a block with a
    state comes first, so few wires go back), those that close a loop when
    following the signal from the sources (what reads well in a loop of blocks
    without direct feedthrough), and a small feedback set
    (:func:`~blocks.diagram_file.layout.greedy_order`, one wire per loop where the
    others cut a loop through two states twice). Each is laid out with the blocks
    nothing feeds in the first layer and next to what they feed. For a diagram of
    at most ``RESTART_LIMIT`` blocks, the two layouts that cross least then get
    ``RESTARTS`` more tries each, from shuffled orders (fixed seeds) and with
    ``SEARCH`` rounds of local search. The crossings compared are those of the
    routed wires.
    """
    names = [n for n, b in diagram.blocks.items() if not isinstance(b, Recorder)]
    present = set(names)
    wires = _wires_between(diagram, present)
    flows: list[list[str] | None] = []
    try:
        order = [n for n in feedthrough_order(diagram) if n in present]
    except Exception:  # an algebraic loop: no execution order to follow
        order = None
    if order is not None:  # a block without outputs waits for nothing in the execution
        # order, but is drawn after what feeds it (an output terminal, at the right)
        order.sort(key=lambda n: not diagram.blocks[n].output_ports)
    if order is not None and len(order) == len(names):
        flows.append(order)
    flows.append(None)
    edges = [Edge(c.source.block, c.target.block, 0.0, 0.0) for c in wires]
    flows.append(greedy_order(names, edges))
    small = len(names) <= RESTART_LIMIT
    seen: set[tuple] = set()
    tried: list[tuple[int, int, list[str] | None, bool, bool]] = []
    best: RoutedLayout | None = None
    for flow in flows:
        for late in (False, True):
            _order, back, layer_of = layering(names, edges, flow, late_sources=late)
            for buses in (True, False) if small else (True,):
                choice = (tuple(back), tuple(layer_of[n] for n in names), buses)
                if choice in seen and not small:
                    continue  # a big diagram draws each choice of layers once
                routed = _route(diagram, names, flow, seed=None, late_sources=late, buses=buses)
                if best is None or routed.crossings < best.crossings:
                    best = routed
                if choice not in seen and buses:  # restarts of equal choices would be alike
                    tried.append((routed.crossings, len(tried), flow, late, buses))
                seen.add(choice)
    assert best is not None
    if small:
        first = best.crossings
        for count, _i, flow, late, buses in sorted(tried)[:2]:
            if count > first + max(2, first // 4):
                continue  # too far behind to catch up
            for seed in range(1, RESTARTS + 1):
                if best.crossings == 0:
                    break
                routed = _route(
                    diagram, names, flow, seed=seed, late_sources=late, search=SEARCH, buses=buses
                )
                if routed.crossings < best.crossings:
                    best = routed
    return _drawing(diagram, best)


def _draw(
    diagram: Diagram,
    names: list[str],
    order: list[str] | None,
    *,
    seed: int | None = None,
    late_sources: bool = False,
) -> Drawing:
    """The drawing with the feedback wires chosen by ``order`` (see :func:`layered_layout`)."""
    return _drawing(diagram, _route(diagram, names, order, seed=seed, late_sources=late_sources))


def _route(
    diagram: Diagram,
    names: list[str],
    order: list[str] | None,
    *,
    seed: int | None,
    late_sources: bool,
    search: int = 0,
    buses: bool = True,
) -> RoutedLayout:
    """Lay out and route: the wires of each output port as one tree (see :mod:`routing`)."""
    wires = _wires_between(diagram, set(names))
    heights = {n: _box_height(diagram, n) for n in names}
    edges = [
        Edge(
            c.source.block,
            c.target.block,
            _port_dy(diagram, c.source.block, c.source.port, output=True),
            _port_dy(diagram, c.target.block, c.target.port, output=False),
        )
        for c in wires
    ]
    layout = layered_layout(
        names,
        heights,
        edges,
        margin=MARGIN,
        order=order,
        seed=seed,
        late_sources=late_sources,
        search=search,
        buses=buses,
    )
    n_layers = len(layout.layers)
    box_w = {n: _box_width(diagram, n) for n in names}
    col_w = [
        max((box_w[n] for n in layer if isinstance(n, str)), default=0.0) for layer in layout.layers
    ]
    layer_of, top = layout.layer_of, layout.top
    ends = [(top[e.source] + e.source_dy, top[e.target] + e.target_dy) for e in edges]

    lanes = {i: layout.bottom + LANE * (rank + 1) for i, rank in layout.lane_of.items()}

    # the hops: a net's in the gap after its port (with its feedback wires' stubs), then
    # one per gap for each chain of dummies (the net's bus, or a wire's own), and the
    # feedback wires' stubs before their targets
    n_nets, n_wires = len(layout.nets), len(edges)
    left: dict[tuple[int, int], list[float]] = {}  # (gap, hop key) -> heights in from the left
    right: dict[tuple[int, int], list[float]] = {}
    steps: list[list[Step]] = []
    for i, e in enumerate(edges):
        n = layout.net_of[i]
        a, b = layer_of[e.source], layer_of[e.target]
        y0, y1 = ends[i]
        if i in lanes:
            left.setdefault((a, n), [y0]).append(lanes[i])
            right.setdefault((a, n), [])
            left[(b - 1, n_nets + i)] = []
            right[(b - 1, n_nets + i)] = [lanes[i], y1]
            steps.append(
                [
                    Step(a, n, y0, lanes[i], to_left=True),
                    Step(b - 1, n_nets + i, lanes[i], y1, from_left=False),
                ]
            )
            continue
        c = layout.chain_of[i]
        ys = [y0, *(layout.dummy_y[(c, k)] for k in range(a + 1, b)), y1]
        way = []
        for k in range(a, b):
            key = n if k == a else n_nets + n_wires + c
            left.setdefault((k, key), [ys[k - a]])
            right.setdefault((k, key), []).append(ys[k - a + 1])
            way.append(Step(k, key, ys[k - a], ys[k - a + 1]))
        steps.append(way)
    hops: dict[int, list[Hop]] = {g: [] for g in range(-1, n_layers)}
    for (gap, key), ys in left.items():
        ins = tuple(dict.fromkeys(ys))
        outs = tuple(dict.fromkeys(right[(gap, key)]))
        hops[gap].append(Hop(key, ins, outs))

    tracks: dict[int, Tracks] = {}
    gap_start: dict[int, float] = {}
    col_x: list[float] = []
    x = float(MARGIN)
    for g in range(-1, n_layers):
        if g >= 0:
            col_x.append(x)
            x += col_w[g]
        tracks[g] = assign_tracks(hops[g])
        n = tracks[g].count
        gap_start[g] = x
        inner = 0 <= g < n_layers - 1
        x += max(MIN_GAP if inner else 0.0, TRACK * (n + 1) if n else 0.0)
    width = x + MARGIN
    boxes = {  # every box as wide as its column: output ports on the column's right edge
        n: (col_x[layer_of[n]], top[n], col_w[layer_of[n]], heights[n]) for n in names
    }
    ports = [
        (
            (boxes[c.source.block][0] + boxes[c.source.block][2], y0),
            (boxes[c.target.block][0], y1),
        )
        for c, (y0, y1) in zip(wires, ends, strict=True)
    ]
    polylines = route(ports, steps, tracks, gap_start)
    height = (max(lanes.values()) if lanes else layout.bottom) + MARGIN
    count = crossings(polylines, [str(c.source) for c in wires])
    return RoutedLayout(names, boxes, wires, polylines, set(layout.feedback), width, height, count)


def _drawing(diagram: Diagram, routed: RoutedLayout) -> Drawing:
    """The SVG document of a routed layout."""
    width, height, boxes = routed.width, routed.height, routed.boxes
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="sans-serif" font-size="11">',
        "<defs><marker id='arrow' viewBox='0 0 10 10' refX='10' refY='5' markerWidth='7' "
        "markerHeight='7' orient='auto-start-reverse'><path d='M 0 0 L 10 5 L 0 10 z' "
        "fill='#333'/></marker></defs>",
        f"<title>{escape(diagram.name)}</title>",
        '<rect width="100%" height="100%" fill="white"/>',
    ]
    for n in routed.names:
        parts.extend(_box(diagram, n, boxes[n]))
    feedback = routed.feedback
    for i, (c, line) in enumerate(zip(routed.wires, routed.polylines, strict=True)):
        d = "M " + " L ".join(f"{_num(px)} {_num(py)}" for px, py in line)
        color = "#b04a2f" if i in feedback else "#333"
        parts.append(
            f'<path class="wire" data-source={quoteattr(str(c.source))} '
            f'data-target={quoteattr(str(c.target))} d="{d}" fill="none" stroke="{color}" '
            f'stroke-width="1.3" marker-end="url(#arrow)"><title>{escape(str(c))}</title></path>'
        )
    for (px, py), source in _junctions(routed):
        parts.append(
            f'<circle class="junction" data-source={quoteattr(source)} cx="{_num(px)}" '
            f'cy="{_num(py)}" r="2.5" fill="#333"/>'
        )
    parts.append("</svg>")
    svg = "\n".join(parts) + "\n"
    return Drawing(**{f.name: getattr(routed, f.name) for f in fields(routed)}, svg=svg)


def _junctions(routed: RoutedLayout) -> list[tuple[tuple[float, float], str]]:
    """The points where the wires of one output port branch (a dot is drawn on each)."""
    by_source: dict[str, list[list[tuple[float, float]]]] = {}
    for c, line in zip(routed.wires, routed.polylines, strict=True):
        by_source.setdefault(str(c.source), []).append(line)
    out: dict[tuple[float, float], str] = {}
    for source, lines in by_source.items():
        for a, b in itertools.combinations(lines, 2):
            p = _branch_point(a, b)
            if p is not None and p != a[0]:
                out.setdefault(p, source)
    return sorted(out.items(), key=lambda t: (t[1], t[0]))


def _branch_point(a: list[tuple[float, float]], b: list[tuple[float, float]]):
    """Where two polylines from one point part (None if one is a prefix of the other)."""
    i = j = 0
    p = a[0]
    while i + 1 < len(a) and j + 1 < len(b):
        da = (_sign(a[i + 1][0] - p[0]), _sign(a[i + 1][1] - p[1]))
        db = (_sign(b[j + 1][0] - p[0]), _sign(b[j + 1][1] - p[1]))
        if da != db:
            return p
        # walk both to the nearer of their next corners
        na, nb = a[i + 1], b[j + 1]
        if abs(na[0] - p[0]) + abs(na[1] - p[1]) <= abs(nb[0] - p[0]) + abs(nb[1] - p[1]):
            p = na
        else:
            p = nb
        if p == a[i + 1]:
            i += 1
        if p == b[j + 1]:
            j += 1
    return None


def _sign(v: float) -> int:
    return (v > 0) - (v < 0)


def _wires_between(diagram: Diagram, present: set[str]) -> list[Connection]:
    """The connections drawn: those between two of the ``present`` blocks (not the recorder)."""
    return [
        c for c in diagram.connections if c.source.block in present and c.target.block in present
    ]


def _num(value: float) -> str:
    """A coordinate, exactly (whole numbers without a decimal point)."""
    return f"{value:.10g}"


def _box_height(diagram: Diagram, name: str) -> float:
    block = diagram.blocks[name]
    return HEAD + PORT_GAP * max(len(block.input_ports), len(block.output_ports), 1)


def _port_dy(diagram: Diagram, block: str, port: str, *, output: bool) -> float:
    """A port's height below the top of its box."""
    ports = diagram.blocks[block].output_ports if output else diagram.blocks[block].input_ports
    index = next(i for i, p in enumerate(ports) if p.name == port)
    return HEAD + PORT_GAP * (index + 0.5)


def _caption(diagram: Diagram, name: str) -> str:
    block = diagram.blocks[name]
    if isinstance(block, Subsystem):
        return block.label  # its type: the component's name
    if isinstance(block, InterfaceTerminal):
        return block.caption
    kind = block.type_name or type(block).__name__
    rate = f"dt {block.sample_time.period:g} s" if block.sample_time else "every tick"
    return f"{kind}, {rate}"


def _box_width(diagram: Diagram, name: str) -> float:
    """Wide enough for the caption and for an input and an output label side by side."""
    block = diagram.blocks[name]
    signs = [f"{sign} " for sign in _input_signs(block)] or [""] * len(block.input_ports)
    labels = [f"{s}{p.name} [{p.width}]" for s, p in zip(signs, block.input_ports, strict=True)]
    labels += [f"{p.name} [{p.width}]" for p in block.output_ports]
    widest_port = max((len(t) for t in labels), default=0)
    chars = max(len(name) * 1.15, len(_caption(diagram, name)), 2 * widest_port + 4)
    return float(math.ceil(max(BOX_W, CHAR_W * chars + 16)))  # whole: exact coordinates


def _box(diagram: Diagram, name: str, box: tuple[float, float, float, float]) -> list[str]:
    x, y, w, h = box
    block = diagram.blocks[name]
    if isinstance(block, Subsystem):  # a box with a frame inside it: it holds a diagram
        out = [
            f'<rect class="block subsystem" data-block={quoteattr(name)} '
            f'data-type={quoteattr(block.label)} x="{_num(x)}" y="{_num(y)}" width="{_num(w)}" '
            f'height="{_num(h)}" rx="6" fill="#fbf3e4" stroke="#335" stroke-width="1.2"/>',
            f'<rect x="{_num(x + 3)}" y="{_num(y + 3)}" width="{_num(w - 6)}" '
            f'height="{_num(h - 6)}" rx="4" fill="none" stroke="#335" stroke-width="0.6" '
            'pointer-events="none"/>',
        ]
    else:  # a block, or an interface port drawn inside its subsystem (round, grey)
        terminal = isinstance(block, InterfaceTerminal)
        out = [
            f'<rect class="{"block terminal" if terminal else "block"}" '
            f'data-block={quoteattr(name)} x="{_num(x)}" y="{_num(y)}" '
            f'width="{_num(w)}" height="{_num(h)}" rx="{18 if terminal else 6}" '
            f'fill="{"#f1f1f1" if terminal else "#eef3fb"}" stroke="#335" stroke-width="1.2"/>',
        ]
    out += [
        f'<text x="{x + w / 2:.1f}" y="{y + 15:.1f}" text-anchor="middle" font-weight="bold" '
        f'font-size="12">{escape(name)}</text>',
        f'<text x="{x + w / 2:.1f}" y="{y + 29:.1f}" text-anchor="middle" fill="#556">'
        f"{escape(_caption(diagram, name))}</text>",
    ]
    signs = _input_signs(block)
    for i, port in enumerate(block.input_ports):
        py = y + HEAD + PORT_GAP * (i + 0.5)
        out.append(
            f'<circle data-port={quoteattr(f"{name}.{port.name}")} cx="{_num(x)}" cy="{_num(py)}" '
            'r="2.5" fill="#335"/>'
        )
        sign = f'<tspan font-weight="bold">{signs[i]}</tspan> ' if signs else ""
        out.append(
            f'<text x="{x + 6:.1f}" y="{py + 4:.1f}">{sign}{escape(port.name)} '
            f"[{port.width}]</text>"
        )
    for i, port in enumerate(block.output_ports):
        py = y + HEAD + PORT_GAP * (i + 0.5)
        out.append(
            f'<circle data-port={quoteattr(f"{name}.{port.name}")} cx="{_num(x + w)}" '
            f'cy="{_num(py)}" r="2.5" fill="#335"/>'
        )
        out.append(
            f'<text x="{x + w - 6:.1f}" y="{py + 4:.1f}" text-anchor="end">'
            f"{escape(port.name)} [{port.width}]</text>"
        )
    return out


def _input_signs(block) -> list[str]:
    """The sign of each input of a sum (``+``, ``−``), drawn beside its port; else none."""
    signs = getattr(block, "signs", None) if block.type_name == "sum" else None
    if not isinstance(signs, str) or len(signs) != len(block.input_ports):
        return []
    return ["+" if c == "+" else "\u2212" for c in signs]
