"""An SVG picture of a diagram: blocks as boxes in layers, wires as arrows.

Layers follow the signal flow: a block sits one column right of the furthest
block that feeds it, counting only wires that go forward in the execution
order; the other wires (feedback through a state) are drawn as loops under
the boxes. Input ports are on a box's left edge, outputs on its right. The
recorder is left out. No layout library is needed.
"""

from __future__ import annotations

from xml.sax.saxutils import escape

from blocks.engine.diagram import Diagram
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import feedthrough_order

BOX_W, PORT_GAP, HEAD, CHAR_W = 150, 18, 38, 6.2
COL_GAP, ROW_GAP, MARGIN = 90, 36, 30


def diagram_svg(diagram: Diagram) -> str:
    """The SVG document of ``diagram``."""
    names = [n for n in _order(diagram) if not isinstance(diagram.blocks[n], Recorder)]
    position = {n: i for i, n in enumerate(names)}
    wires = [
        c for c in diagram.connections if c.source.block in position and c.target.block in position
    ]
    feeding: dict[str, list[str]] = {n: [] for n in names}  # forward wires, by target
    for c in wires:
        if position[c.source.block] < position[c.target.block]:
            feeding[c.target.block].append(c.source.block)
    layer = {n: 0 for n in names}
    for n in names:  # in execution order: every source's layer is known already
        layer[n] = max((layer[s] + 1 for s in feeding[n]), default=0)
    columns: dict[int, list[str]] = {}
    for n in names:
        columns.setdefault(layer[n], []).append(n)
    box_w = {n: _box_width(diagram, n) for n in names}
    col_w = {col: max(box_w[n] for n in members) for col, members in columns.items()}
    col_x, x = {}, float(MARGIN)
    for col in sorted(columns):
        col_x[col] = x
        x += col_w[col] + COL_GAP
    boxes: dict[str, tuple[float, float, float, float]] = {}
    height = 0.0
    for col, members in columns.items():
        y = MARGIN
        for n in members:
            block = diagram.blocks[n]
            ports = max(len(block.input_ports), len(block.output_ports), 1)
            h = HEAD + PORT_GAP * ports
            boxes[n] = (col_x[col], y, col_w[col], h)
            y += h + ROW_GAP
        height = max(height, y)
    width = x - COL_GAP + MARGIN
    back = [c for c in wires if position[c.source.block] >= position[c.target.block]]
    loop_of = {id(c): i for i, c in enumerate(back)}  # each feedback wire's loop, by identity
    loop_gap = 22
    total_h = height + MARGIN + loop_gap * len(back)
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{total_h:.0f}" '
        f'viewBox="0 0 {width:.0f} {total_h:.0f}" font-family="sans-serif" font-size="11">',
        "<defs><marker id='arrow' viewBox='0 0 10 10' refX='10' refY='5' markerWidth='7' "
        "markerHeight='7' orient='auto-start-reverse'><path d='M 0 0 L 10 5 L 0 10 z' "
        "fill='#333'/></marker></defs>",
        f"<title>{escape(diagram.name)}</title>",
        '<rect width="100%" height="100%" fill="white"/>',
    ]
    for n in names:
        parts.extend(_box(diagram, n, boxes[n]))
    for c in wires:
        x1, y1 = _port_xy(diagram, boxes, c.source.block, c.source.port, output=True)
        x2, y2 = _port_xy(diagram, boxes, c.target.block, c.target.port, output=False)
        if id(c) in loop_of:
            depth = height + loop_gap * (loop_of[id(c)] + 1)
            d = f"M {x1:.1f} {y1:.1f} h 14 V {depth:.1f} H {x2 - 14:.1f} V {y2:.1f} H {x2:.1f}"
            color = "#b04a2f"
        else:
            mid = (x1 + x2) / 2
            d = f"M {x1:.1f} {y1:.1f} C {mid:.1f} {y1:.1f}, {mid:.1f} {y2:.1f}, {x2:.1f} {y2:.1f}"
            color = "#333"
        parts.append(
            f'<path d="{d}" fill="none" stroke="{color}" stroke-width="1.3" '
            f'marker-end="url(#arrow)"><title>{escape(str(c))}</title></path>'
        )
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def _order(diagram: Diagram) -> list[str]:
    try:
        return feedthrough_order(diagram)
    except Exception:  # an algebraic loop: draw in the order written
        return list(diagram.blocks)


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
    return max(BOX_W, CHAR_W * chars + 16)


def _box(diagram: Diagram, name: str, box: tuple[float, float, float, float]) -> list[str]:
    x, y, w, h = box
    block = diagram.blocks[name]
    out = [
        f'<rect x="{x:.1f}" y="{y:.1f}" width="{w}" height="{h}" rx="6" fill="#eef3fb" '
        f'stroke="#335" stroke-width="1.2"/>',
        f'<text x="{x + w / 2:.1f}" y="{y + 15:.1f}" text-anchor="middle" font-weight="bold" '
        f'font-size="12">{escape(name)}</text>',
        f'<text x="{x + w / 2:.1f}" y="{y + 29:.1f}" text-anchor="middle" fill="#556">'
        f"{escape(_caption(diagram, name))}</text>",
    ]
    signs = _input_signs(block)
    for i, port in enumerate(block.input_ports):
        py = y + HEAD + PORT_GAP * (i + 0.5)
        out.append(f'<circle cx="{x:.1f}" cy="{py:.1f}" r="2.5" fill="#335"/>')
        sign = f'<tspan font-weight="bold">{signs[i]}</tspan> ' if signs else ""
        out.append(
            f'<text x="{x + 6:.1f}" y="{py + 4:.1f}">{sign}{escape(port.name)} '
            f"[{port.width}]</text>"
        )
    for i, port in enumerate(block.output_ports):
        py = y + HEAD + PORT_GAP * (i + 0.5)
        out.append(f'<circle cx="{x + w:.1f}" cy="{py:.1f}" r="2.5" fill="#335"/>')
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


def _port_xy(diagram: Diagram, boxes: dict, block: str, port: str, *, output: bool):
    x, y, w, _h = boxes[block]
    ports = diagram.blocks[block].output_ports if output else diagram.blocks[block].input_ports
    index = next(i for i, p in enumerate(ports) if p.name == port)
    return (x + w if output else x), y + HEAD + PORT_GAP * (index + 0.5)
