"""The drawing a reader can follow (issue 14, item 5), checked on the SVG's geometry.

The checks read the SVG back (boxes from ``rect.block``, ports from ``circle[data-port]``,
wires from ``path.wire`` with their ``title``) and test it with geometry written here,
independent of the router's bookkeeping:

* no wire segment meets the interior of a box;
* no two wires share a collinear overlapping segment, except wires from the same
  output port, which may share their first segment (from the port to where they branch);
* every wire starts at its source port and ends at its target port, leaving
  rightwards and arriving from the left;
* the SVG parses; Figure 1 has fewer crossings than the old drawing had.

The old drawing (Bezier wires; commit eb5f8d1) had 57 crossings on Figure 1 and on
figure1_continuous, 2 on pid_lookup, 0 on pid_multirate, counted by :func:`proper_crossings`
on its paths flattened to 32 pieces each.
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from blocks.diagram_file import DiagramFileError, load_diagram, load_text
from blocks.diagram_file.drawing import _draw, draw, wire_crossings

SVG = "{http://www.w3.org/2000/svg}"
DIAGRAMS = sorted((Path(__file__).parents[2] / "diagrams").glob("*.yaml"))
OLD_FIGURE1_CROSSINGS = 57

Point = tuple[float, float]


def chain(n: int) -> str:
    """A constant through ``n`` gains in a row."""
    lines = ["base_step: 0.01", "duration: 1", "blocks:", "  c: {type: constant, value: 1}"]
    lines += [f"  g{i}: {{type: gain}}" for i in range(n)]
    lines += ["connections:", "  - c.y -> g0.u"]
    lines += [f"  - g{i}.y -> g{i + 1}.u" for i in range(n - 1)]
    return "\n".join([*lines, f"record: [g{n - 1}.y]", ""])


LOOP = """\
base_step: 0.01
duration: 1
blocks:
  r: {type: constant, value: 1}
  e: {type: sum, signs: "+-"}
  k: {type: gain}
  p: {type: unit_delay, dt: 0.01}
  d: {type: unit_delay, dt: 0.01}
  e2: {type: sum, signs: "+-"}
connections:
  - r.y -> e.u1
  - e.y -> k.u
  - k.y -> e2.u1
  - e2.y -> p.u
  - p.y -> d.u
  - p.y -> e.u2
  - d.y -> e2.u2
record: [p.y]
"""


def fan_out(n: int) -> str:
    """One constant feeding ``n`` gains, and a sum of the last two; plus a long wire."""
    lines = ["base_step: 0.01", "duration: 1", "blocks:", "  c: {type: constant, value: 1}"]
    lines += [f"  g{i}: {{type: gain}}" for i in range(n)]
    lines += [
        '  s: {type: sum, signs: "+-"}',
        "  h: {type: gain}",
        '  s2: {type: sum, signs: "++"}',
    ]
    lines += ["connections:"] + [f"  - c.y -> g{i}.u" for i in range(n)]
    lines += [f"  - g{n - 1}.y -> s.u1", f"  - g{n - 2}.y -> s.u2", "  - s.y -> h.u"]
    lines += ["  - h.y -> s2.u1", "  - c.y -> s2.u2"]
    return "\n".join([*lines, "record: [s2.y]", ""])


def generated() -> dict[str, object]:
    return {
        "chain": load_text(chain(6), "chain.yaml").diagram,
        "loop": load_text(LOOP, "loop.yaml").diagram,
        "fan_out": load_text(fan_out(5), "fan.yaml").diagram,
    }


def shipped() -> list[object]:
    out = []
    for path in DIAGRAMS:
        try:
            out.append(pytest.param(load_diagram(path, resolve_code=False).diagram, id=path.stem))
        except DiagramFileError as error:  # figure1_fmu needs an exported FMU
            out.append(pytest.param(None, id=path.stem, marks=pytest.mark.skip(str(error)[:200])))
    return out


def every_diagram() -> list[object]:
    return shipped() + [pytest.param(d, id=name) for name, d in generated().items()]


def parse(svg: str):
    """Boxes, ports and wires read back from the SVG text."""
    root = ET.fromstring(svg)
    boxes = {
        r.get("data-block"): tuple(float(r.get(k)) for k in ("x", "y", "width", "height"))
        for r in root.iter(f"{SVG}rect")
        if r.get("class") == "block"
    }
    ports = {
        c.get("data-port"): (float(c.get("cx")), float(c.get("cy")))
        for c in root.iter(f"{SVG}circle")
        if c.get("data-port")
    }
    wires = []
    for p in root.iter(f"{SVG}path"):
        if p.get("class") != "wire":
            continue
        words = p.get("d").replace("M", " ").replace("L", " ").split()
        numbers = [float(w) for w in words]
        points = list(zip(numbers[::2], numbers[1::2], strict=True))
        wires.append((p.find(f"{SVG}title").text, points))
    return boxes, ports, wires


def segments(points: list[Point]) -> list[tuple[Point, Point]]:
    return list(itertools.pairwise(points))


def meets_interior(a: Point, b: Point, box: tuple[float, ...]) -> bool:
    """Whether the axis-parallel segment ``a b`` has a point strictly inside ``box``."""
    x, y, w, h = box
    lo_x, hi_x = sorted((a[0], b[0]))
    lo_y, hi_y = sorted((a[1], b[1]))
    return lo_x < x + w and hi_x > x and lo_y < y + h and hi_y > y


def overlap(s: tuple[Point, Point], r: tuple[Point, Point]) -> bool:
    """Whether two axis-parallel segments lie on one line and share more than a point."""
    (a, b), (c, d) = s, r
    if a[1] == b[1] == c[1] == d[1]:
        lo, hi = max(min(a[0], b[0]), min(c[0], d[0])), min(max(a[0], b[0]), max(c[0], d[0]))
        return hi > lo
    if a[0] == b[0] == c[0] == d[0]:
        lo, hi = max(min(a[1], b[1]), min(c[1], d[1])), min(max(a[1], b[1]), max(c[1], d[1]))
        return hi > lo
    return False


def proper_crossings(wires: list[tuple[str, list[Point]]]) -> int:
    """Points where two wires from different output ports cross, strictly inside both segments."""

    def side(p: Point, q: Point, r: Point) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    count = 0
    for (ta, a), (tb, b) in itertools.combinations(wires, 2):
        if ta.split("->")[0] == tb.split("->")[0]:
            continue
        for (p, q), (r, s) in itertools.product(segments(a), segments(b)):
            d1, d2, d3, d4 = side(r, s, p), side(r, s, q), side(p, q, r), side(p, q, s)
            if d1 * d2 < 0 and d3 * d4 < 0:
                count += 1
    return count


@pytest.mark.parametrize("diagram", every_diagram())
def test_no_wire_passes_through_a_box(diagram):
    boxes, _ports, wires = parse(draw(diagram).svg)
    assert boxes and wires
    for title, points in wires:
        for a, b in segments(points):
            assert a[0] == b[0] or a[1] == b[1], f"{title}: {a} {b} is not orthogonal"
            for name, box in boxes.items():
                assert not meets_interior(a, b, box), f"{title} runs through {name}"


@pytest.mark.parametrize("diagram", every_diagram())
def test_no_two_wires_share_a_segment(diagram):
    _boxes, _ports, wires = parse(draw(diagram).svg)
    for (ta, a), (tb, b) in itertools.combinations(wires, 2):
        same_port = ta.split("->")[0] == tb.split("->")[0]
        for i, s in enumerate(segments(a)):
            for j, r in enumerate(segments(b)):
                if same_port and i == 0 and j == 0:
                    continue  # the run out of the port, up to the branch point
                assert not overlap(s, r), f"{ta} and {tb} share {s} / {r}"


@pytest.mark.parametrize("diagram", every_diagram())
def test_every_wire_joins_its_two_ports(diagram):
    _boxes, ports, wires = parse(draw(diagram).svg)
    drawn = [
        c for c in diagram.connections if diagram.blocks[c.target.block].type_name != "recorder"
    ]
    assert sorted(t for t, _ in wires) == sorted(str(c) for c in drawn)
    for title, points in wires:
        source, target = (s.strip() for s in title.split("->"))
        assert points[0] == ports[source], title
        assert points[-1] == ports[target], title
        assert points[1][0] > points[0][0] and points[1][1] == points[0][1], "leaves rightwards"
        assert points[-2][0] < points[-1][0] and points[-2][1] == points[-1][1], "enters from left"


@pytest.mark.parametrize("diagram", every_diagram())
def test_the_crossing_count_is_the_one_on_the_picture(diagram):
    drawing = draw(diagram)
    _boxes, _ports, wires = parse(drawing.svg)
    assert drawing.crossings == proper_crossings(wires) == wire_crossings(diagram)


def test_figure1_crosses_less_than_the_old_drawing():
    diagram = load_diagram(DIAGRAMS[0].with_name("figure1.yaml"), resolve_code=False).diagram
    count = wire_crossings(diagram)
    assert count < OLD_FIGURE1_CROSSINGS / 2, count


def test_the_generated_diagrams_draw_with_the_crossings_they_need():
    """None: the loop is drawn in its execution order (the delays first), one wire back."""
    counts = {name: wire_crossings(d) for name, d in generated().items()}
    assert counts == {"chain": 0, "loop": 0, "fan_out": 0}


def test_feedback_wires_run_below_every_box_each_on_its_lane():
    """Following the signal from r, the loop has two wires back, each on its own lane."""
    diagram = load_text(LOOP, "loop.yaml").diagram
    drawing = _draw(diagram, [n for n in diagram.blocks if n != "recorder"], None)
    assert drawing.crossings == 1  # the two loops interleave: they cross once below the boxes
    _boxes, _ports, wires = parse(drawing.svg)
    assert drawing.crossings == proper_crossings(wires)
    bottom = max(y + h for _x, y, _w, h in drawing.boxes.values())
    lanes = []
    for i in drawing.feedback:
        low = max(y for _x, y in drawing.polylines[i])
        assert low > bottom
        lanes.append(low)
    assert len(drawing.feedback) == 2 and len(set(lanes)) == 2


def test_names_are_escaped():
    text = LOOP.replace("description", "x")
    diagram = load_text(text, "loop.yaml").diagram
    diagram.name = "<a & b>"
    svg = draw(diagram).svg
    ET.fromstring(svg)
    assert "&lt;a &amp; b&gt;" in svg


def tangle(seed: int) -> str:
    """A random diagram of sums, gains and unit delays, wired at random (loops through delays)."""
    import random

    r = random.Random(seed)
    n = r.randint(8, 25)
    kinds = [r.choice(["sum", "gain", "delay"]) for _ in range(n)]
    block = {
        "sum": '{type: sum, signs: "+-+"}',
        "gain": "{type: gain}",
        "delay": "{type: unit_delay, dt: 0.01}",
    }
    lines = ["base_step: 0.01", "duration: 1", "blocks:", "  src: {type: constant, value: 1}"]
    lines += [f"  b{i}: {block[k]}" for i, k in enumerate(kinds)]
    lines.append("connections:")
    for i, kind in enumerate(kinds):
        for port in ["u1", "u2", "u3"] if kind == "sum" else ["u"]:
            j = r.randrange(-1, n)
            # a wire back to an earlier block only out of a delay: no algebraic loop
            ok = j >= 0 and (j < i or kinds[j] == "delay")
            lines.append(f"  - {f'b{j}' if ok else 'src'}.y -> b{i}.{port}")
    return "\n".join([*lines, "record: [src.y]", ""])


@pytest.mark.parametrize("seed", range(12))
def test_random_tangles_keep_every_rule(seed):
    diagram = load_text(tangle(seed), "tangle.yaml").diagram
    names = [n for n in diagram.blocks if n != "recorder"]
    for drawing in (draw(diagram), _draw(diagram, names, None)):
        boxes, ports, wires = parse(drawing.svg)
        for title, points in wires:
            assert points[0] == ports[title.split("->")[0].strip()]
            assert points[-1] == ports[title.split("->")[1].strip()]
            for a, b in segments(points):
                assert a[0] == b[0] or a[1] == b[1]
                assert not any(meets_interior(a, b, box) for box in boxes.values()), title
        for (ta, a), (tb, b) in itertools.combinations(wires, 2):
            same_port = ta.split("->")[0] == tb.split("->")[0]
            for i, s in enumerate(segments(a)):
                for j, q in enumerate(segments(b)):
                    assert (same_port and i == j == 0) or not overlap(s, q), (ta, tb)
        assert drawing.crossings == proper_crossings(wires)
