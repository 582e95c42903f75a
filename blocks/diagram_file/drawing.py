"""An SVG picture of a diagram: blocks as boxes in layers, wires as orthogonal arrows.

The layout is a layered (Sugiyama) one, written in pure Python
(:mod:`blocks.diagram_file.layout`, which says why not graphviz): layers follow
the signal flow, feedback wires (through a state) are reversed for the layering,
and barycentre sweeps reduce the crossings. The wires are routed by
:mod:`blocks.diagram_file.routing`: out of an output port rightwards, into an
input port from the left, vertical runs only in the gaps between layers and each
on its own track, feedback wires along their own lanes below all boxes; no wire
passes through a box and no two wires share a segment (wires from one output
port share their first run, up to their branch point).

Input ports are on a box's left edge, outputs on its right; a sum's inputs show
their signs. The recorder is left out. All text is XML-escaped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

from blocks.diagram_file.layout import Edge, Layout, layered_layout
from blocks.diagram_file.routing import LANE, MIN_GAP, TRACK, Hop, assign_tracks, crossings, route
from blocks.engine.diagram import Connection, Diagram
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import feedthrough_order

BOX_W, PORT_GAP, HEAD, CHAR_W = 150, 18, 38, 6.2
MARGIN = 30

Box = tuple[float, float, float, float]


@dataclass
class Drawing:
    """A diagram laid out and routed: its boxes, each wire's polyline, and its SVG.

    ``wires[i]`` is drawn as ``polylines[i]``, from the source port to the target port.
    """

    boxes: dict[str, Box]
    wires: list[Connection]
    polylines: list[list[tuple[float, float]]]
    feedback: set[int]
    width: float
    height: float
    svg: str

    @property
    def crossings(self) -> int:
        """How many times two wires cross (wires from one output port not counted together)."""
        return crossings(self.polylines, [str(c.source) for c in self.wires])


def diagram_svg(diagram: Diagram) -> str:
    """The SVG document of ``diagram``."""
    return draw(diagram).svg


def wire_crossings(diagram: Diagram) -> int:
    """How many times two wires cross in the drawing of ``diagram`` (``blocks show`` says)."""
    return draw(diagram).crossings


def draw(diagram: Diagram) -> Drawing:
    """Lay out and route ``diagram``: the boxes, the wires, and the SVG document.

    Two choices of the feedback wires are drawn and the one with fewer crossings
    kept: those against the execution order (a block with a state comes first, so
    few wires go back), and those that close a loop when following the signal from
    the sources (what reads well in a loop of blocks without direct feedthrough).
    """
    names = [n for n, b in diagram.blocks.items() if not isinstance(b, Recorder)]
    present = set(names)
    candidates = [_draw(diagram, names, None)]
    try:
        order = [n for n in feedthrough_order(diagram) if n in present]
    except Exception:  # an algebraic loop: no execution order to follow
        order = None
    if order is not None and len(order) == len(names):
        candidates.append(_draw(diagram, names, order))
    return min(candidates, key=lambda d: d.crossings)


def _draw(diagram: Diagram, names: list[str], order: list[str] | None) -> Drawing:
    """The drawing with the feedback wires chosen by ``order`` (see :func:`layered_layout`)."""
    present = set(names)
    wires = [
        c for c in diagram.connections if c.source.block in present and c.target.block in present
    ]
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
    layout = layered_layout(names, heights, edges, margin=MARGIN, order=order)
    n_layers = len(layout.layers)
    box_w = {n: _box_width(diagram, n) for n in names}
    col_w = [
        max((box_w[n] for n in layer if isinstance(n, str)), default=0.0) for layer in layout.layers
    ]

    hops: dict[int, list[Hop]] = {g: [] for g in range(-1, n_layers)}
    ends: list[tuple[float, float]] = []  # each wire's source y and target y
    for i, (c, e) in enumerate(zip(wires, edges, strict=True)):
        y0 = layout.top[c.source.block] + e.source_dy
        y1 = layout.top[c.target.block] + e.target_dy
        ends.append((y0, y1))
        a, b = layout.layer_of[c.source.block], layout.layer_of[c.target.block]
        if i in layout.forward:
            ys = [y0, *layout.forward[i], y1]
            for k in range(b - a):
                hops[a + k].append(Hop(i, ys[k], ys[k + 1]))
        else:
            hops[a].append(Hop(i, y0, None))
            hops[b - 1].append(Hop(i, None, y1))
    lanes: dict[int, float] = {}
    by_span = sorted(
        layout.feedback,
        key=lambda i: (edges[i].source != edges[i].target, _span(layout, edges[i]), i),
    )
    for rank, i in enumerate(by_span):
        lanes[i] = layout.bottom + LANE * (rank + 1)

    gap_start: dict[int, float] = {}
    col_x: list[float] = []
    x = float(MARGIN)
    for g in range(-1, n_layers):
        if g >= 0:
            col_x.append(x)
            x += col_w[g]
        _tracks, n = assign_tracks(hops[g], lanes)
        gap_start[g] = x
        inner = 0 <= g < n_layers - 1
        x += max(MIN_GAP if inner else 0.0, TRACK * (n + 1) if n else 0.0)
    width = x + MARGIN
    boxes = {  # every box as wide as its column: output ports on the column's right edge
        n: (col_x[layout.layer_of[n]], layout.top[n], col_w[layout.layer_of[n]], heights[n])
        for n in names
    }
    ports = [
        (
            (boxes[c.source.block][0] + boxes[c.source.block][2], y0),
            (boxes[c.target.block][0], y1),
        )
        for c, (y0, y1) in zip(wires, ends, strict=True)
    ]
    polylines = route(ports, hops, gap_start, lanes)
    height = (max(lanes.values()) if lanes else layout.bottom) + MARGIN
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="sans-serif" font-size="11">',
        "<defs><marker id='arrow' viewBox='0 0 10 10' refX='10' refY='5' markerWidth='7' "
        "markerHeight='7' orient='auto-start-reverse'><path d='M 0 0 L 10 5 L 0 10 z' "
        "fill='#333'/></marker></defs>",
        f"<title>{escape(diagram.name)}</title>",
        '<rect width="100%" height="100%" fill="white"/>',
    ]
    for n in names:
        parts.extend(_box(diagram, n, boxes[n]))
    feedback = set(layout.feedback)
    for i, (c, line) in enumerate(zip(wires, polylines, strict=True)):
        d = "M " + " L ".join(f"{_num(px)} {_num(py)}" for px, py in line)
        color = "#b04a2f" if i in feedback else "#333"
        parts.append(
            f'<path class="wire" data-source={quoteattr(str(c.source))} '
            f'data-target={quoteattr(str(c.target))} d="{d}" fill="none" stroke="{color}" '
            f'stroke-width="1.3" marker-end="url(#arrow)"><title>{escape(str(c))}</title></path>'
        )
    parts.append("</svg>")
    svg = "\n".join(parts) + "\n"
    return Drawing(boxes, wires, polylines, feedback, width, height, svg)


def _num(value: float) -> str:
    """A coordinate, exactly (whole numbers without a decimal point)."""
    return f"{value:.10g}"


def _span(layout: Layout, edge: Edge) -> int:
    """How many layers a feedback wire goes back: shorter loops take the upper lanes."""
    return layout.layer_of[edge.source] - layout.layer_of[edge.target]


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
    out = [
        f'<rect class="block" data-block={quoteattr(name)} x="{_num(x)}" y="{_num(y)}" '
        f'width="{_num(w)}" height="{_num(h)}" rx="6" fill="#eef3fb" '
        f'stroke="#335" stroke-width="1.2"/>',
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
