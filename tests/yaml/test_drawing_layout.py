"""The drawing a reader can follow (issue 14, item 5), checked on the SVG's geometry.

The checks read the SVG back (boxes from ``rect.block``, ports from ``circle[data-port]``,
wires from ``path.wire`` with their ``title``, branch dots from ``circle.junction``) and
test it with geometry written here, independent of the router's bookkeeping:

* no wire segment meets the interior of a box;
* no two wires from different output ports share a collinear overlapping segment; the
  wires from one output port are a tree: they run together from the port to where they
  part (a dot marks each such branch point) and never meet again;
* every wire starts at its source port and ends at its target port, leaving
  rightwards and arriving from the left;
* the crossing count is the picture's: the points where wires of two different output
  ports cross (a point where a wire crosses a stretch several wires of one port share
  is one crossing);
* the SVG parses, the drawing is the same every time, and Figure 1 has at most
  ``FIGURE1_CROSSINGS`` crossings.

A diagram with subsystems is checked as ``blocks show`` draws it (its top level, each
subsystem a box, which counts as a box) and with each of its subsystems opened
(``--expand NAME``) and every level opened (``--depth N``); tests/yaml/test_subsystem_drawing.py
checks what those drawings show.

The old drawing (Bezier wires; commit eb5f8d1) had 57 crossings on Figure 1 and on
figure1_continuous, 2 on pid_lookup, 0 on pid_multirate, counted by :func:`proper_crossings`
on its paths flattened to 32 pieces each. The first orthogonal one (commit 40027b6) had 24
on Figure 1 (46 on figure1_delayed), counted then once per pair of wires.

Figure 1 cannot be drawn with fewer than 13 under these rules (ports in their order on
the boxes' sides, wires left to right, the three sums in one layer, xi and xi_dot in
one, Fd in the arm's): see ``test_figure1_has_the_crossings_the_lower_bound_names``.
"""

from __future__ import annotations

import itertools
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from blocks.diagram_file import load_diagram, load_text
from blocks.diagram_file.drawing import _draw, draw, wire_crossings
from blocks.diagram_file.views import drawn_diagram, level_diagram, subsystem_names

SVG = "{http://www.w3.org/2000/svg}"
DIAGRAMS = sorted((Path(__file__).parents[2] / "diagrams").glob("*.yaml"))
OLD_FIGURE1_CROSSINGS = 57
FIGURE1_CROSSINGS = 15  # the drawing's count now (24 before nets were drawn as trees)
FIGURE1_LOWER_BOUND = 13  # 14 with the trajectory in impedance's layer, as it is drawn now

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


#: Subsystems three deep, inline: a loop closed through a delay around ``a``, whose ``b``
#: holds ``c``, with wires through every border and a fan-out across two of them.
NESTED = """\
base_step: 0.01
duration: 1
blocks:
  r: {type: constant, value: 1}
  e: {type: sum, signs: "+-"}
  d: {type: unit_delay, dt: 0.01}
  a:
    type: subsystem
    inputs: {u: [k.u, b.u]}
    outputs: {y: s.y, z: b.y}
    blocks:
      k: {type: gain, K: 2}
      s: {type: sum, signs: "++"}
      b:
        type: subsystem
        inputs: {u: [c.v, g.u]}
        outputs: {y: h.y}
        blocks:
          g: {type: gain, K: 3}
          h: {type: sum, signs: "+-"}
          c:
            type: subsystem
            inputs: {v: m.u}
            outputs: {w: m.y}
            blocks:
              m: {type: gain, K: 5}
        connections:
          - g.y -> h.u1
          - c.w -> h.u2
    connections:
      - k.y -> s.u1
      - b.y -> s.u2
connections:
  - r.y -> e.u1
  - e.y -> a.u
  - a.y -> d.u
  - d.y -> e.u2
record: [a.z, a.b.c.m.y]
"""


def generated() -> dict[str, object]:
    return {
        "chain": load_text(chain(6), "chain.yaml").diagram,
        "loop": load_text(LOOP, "loop.yaml").diagram,
        "fan_out": load_text(fan_out(5), "fan.yaml").diagram,
        "nested": load_text(NESTED, "nested.yaml").diagram,
    }


def views(diagram, name: str) -> list[object]:
    """The drawings of ``diagram`` a user gets: its top level (each subsystem a box), with
    each subsystem opened, with every level opened, and each subsystem's inside alone (the
    report page's)."""
    if diagram.hierarchy is None:
        return [pytest.param(diagram, id=name)]
    out = [pytest.param(drawn_diagram(diagram), id=name)]
    for path in subsystem_names(diagram.hierarchy):
        out.append(pytest.param(drawn_diagram(diagram, [path]), id=f"{name}--expand-{path}"))
        out.append(pytest.param(level_diagram(diagram, path), id=f"{name}--inside-{path}"))
    deepest = max(path.count(".") + 1 for path in subsystem_names(diagram.hierarchy))
    out.append(pytest.param(drawn_diagram(diagram, depth=deepest), id=f"{name}--depth-{deepest}"))
    return out


def runs_fmus(path: Path) -> bool:
    """Whether a shipped diagram has an FMU block (its FMUs are built by the test that draws it)."""
    blocks = yaml.safe_load(path.read_text()).get("blocks") or {}
    return any(isinstance(b, dict) and b.get("type") == "fmu" for b in blocks.values())


def shipped() -> list[object]:
    """The shipped diagrams, but for those of FMUs: they would read whatever FMU the checkout's
    build/ holds (README's `blocks fmu export` makes one), so
    test_the_diagrams_of_fmus_keep_every_rule exports theirs into a temporary folder."""
    out = []
    for path in DIAGRAMS:
        if runs_fmus(path):
            why = "it runs FMUs: test_the_diagrams_of_fmus_keep_every_rule builds them and draws it"
            out.append(pytest.param(None, id=path.stem, marks=pytest.mark.skip(why)))
        else:
            out += views(load_diagram(path, resolve_code=False).diagram, path.stem)
    return out


def every_diagram() -> list[object]:
    return shipped() + [v for name, d in generated().items() for v in views(d, name)]


def parse(svg: str):
    """Boxes, ports and wires read back from the SVG text."""
    root = ET.fromstring(svg)
    boxes = {
        r.get("data-block"): tuple(float(r.get(k)) for k in ("x", "y", "width", "height"))
        for r in root.iter(f"{SVG}rect")
        if "block" in (r.get("class") or "").split()  # a subsystem's box is "block subsystem"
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


def port_of(title: str) -> str:
    """The source port of a wire, from its title ``"a.y -> b.u"``."""
    return title.split("->")[0].strip()


def crossing_points(wires: list[tuple[str, list[Point]]]) -> set[tuple[str, str, Point]]:
    """Each point where wires of two different output ports cross, strictly inside both
    segments, with the two ports (in order): a point is there once, however many wires of
    one port pass through it."""

    def side(p: Point, q: Point, r: Point) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    found = set()
    for (ta, a), (tb, b) in itertools.combinations(wires, 2):
        pa, pb = port_of(ta), port_of(tb)
        if pa == pb:
            continue
        for (p, q), (r, s) in itertools.product(segments(a), segments(b)):
            d1, d2, d3, d4 = side(r, s, p), side(r, s, q), side(p, q, r), side(p, q, s)
            if d1 * d2 < 0 and d3 * d4 < 0:
                t = d3 / (d3 - d4)  # where r s meets p q
                point = (round(r[0] + t * (s[0] - r[0]), 6), round(r[1] + t * (s[1] - r[1]), 6))
                found.add((*sorted((pa, pb)), point))
    return found


def proper_crossings(wires: list[tuple[str, list[Point]]]) -> int:
    """How many points where wires from different output ports cross."""
    return len(crossing_points(wires))


def parting(a: list[Point], b: list[Point]) -> tuple[Point, list[Point], list[Point]]:
    """Where two wires from one port part, and what each runs on from there.

    They are walked together from the port while they go the same way.
    """
    i = j = 0
    p = a[0]
    assert p == b[0]
    while i + 1 < len(a) and j + 1 < len(b):
        na, nb = a[i + 1], b[j + 1]
        way_a = ((na[0] > p[0]) - (na[0] < p[0]), (na[1] > p[1]) - (na[1] < p[1]))
        way_b = ((nb[0] > p[0]) - (nb[0] < p[0]), (nb[1] > p[1]) - (nb[1] < p[1]))
        if way_a != way_b:
            break
        far_a, far_b = abs(na[0] - p[0]) + abs(na[1] - p[1]), abs(nb[0] - p[0]) + abs(nb[1] - p[1])
        p = na if far_a <= far_b else nb
        i += p == na
        j += p == nb
    return p, [p, *a[i + 1 :]], [p, *b[j + 1 :]]


def check_wires_share_only_trunks(wires: list[tuple[str, list[Point]]]) -> set[Point]:
    """Assert that only wires of one port overlap, and only from the port to where they part.

    Returns the points where they part (the branch points).
    """
    branches = set()
    for (ta, a), (tb, b) in itertools.combinations(wires, 2):
        if port_of(ta) != port_of(tb):
            for s, r in itertools.product(segments(a), segments(b)):
                assert not overlap(s, r), f"{ta} and {tb} share {s} / {r}"
            continue
        point, rest_a, rest_b = parting(a, b)
        assert point != a[0], f"{ta} and {tb} part at their port"
        branches.add(point)
        for s, r in itertools.product(segments(rest_a), segments(b)):
            assert not overlap(s, r), f"{ta} meets {tb} again after they part: {s} / {r}"
        for s, r in itertools.product(segments(rest_b), segments(a)):
            assert not overlap(s, r), f"{tb} meets {ta} again after they part: {s} / {r}"
    return branches


def junctions(svg: str) -> set[Point]:
    root = ET.fromstring(svg)
    return {
        (float(c.get("cx")), float(c.get("cy")))
        for c in root.iter(f"{SVG}circle")
        if c.get("class") == "junction"
    }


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
def test_no_two_wires_share_a_segment_but_the_trunk_of_one_port(diagram):
    """The wires of one port are a tree, with a dot where they branch."""
    svg = draw(diagram).svg
    _boxes, _ports, wires = parse(svg)
    assert check_wires_share_only_trunks(wires) == junctions(svg)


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


def figure1():
    return load_diagram(DIAGRAMS[0].with_name("figure1.yaml"), resolve_code=False).diagram


def test_figure1_crosses_less_than_the_old_drawing():
    count = wire_crossings(figure1())
    assert count < OLD_FIGURE1_CROSSINGS / 2, count


def test_figure1_has_at_most_the_crossings_of_the_drawing_now():
    count = wire_crossings(figure1())
    assert FIGURE1_LOWER_BOUND <= count <= FIGURE1_CROSSINGS, count


def test_figure1_has_the_crossings_the_lower_bound_names():
    """Why Figure 1 has at least 13 crossings (14 as it is drawn now), checked on its drawing.

    Every forward wire runs left to right, no wire passes through a box, and a box's
    ports keep their order down its sides. A path of wires and boxes is then a curve
    over x, and two such curves that swap their order between two x cross. Seven
    groups of pairs of nets each need crossings, and no pair is in two groups:

    1. arm.q leaves the arm above arm.x, arm.x_dot and arm.F and reaches the controller
       below e0, e0_dot and x0_ddot. The paths arm.x -> xi -> e0, arm.x_dot -> xi_dot ->
       e0_dot and arm.F -> force_error -> impedance -> x0_ddot -> controller.x0_ddot
       share no net, so arm.q crosses three nets; so does arm.qd: 6.
    2. Fd is in the arm's layer. Above the arm, Fd.y crosses arm.F (force_error's u2
       is below u1); below it, the path Fd.y -> force_error -> impedance -> x0_ddot ->
       controller.x0_ddot crosses the wire arm.F -> controller.F on its way up: 1.
    3. The trajectory's three wires pass impedance above or below it, and reach u1 of
       the three sums (in one layer), whose u2 impedance feeds: each order costs at
       least 2 crossings of a trajectory net with an impedance net; 3 if the trajectory
       is in impedance's layer, above or below it, as the drawing has it now (the
       wires then start on one side of impedance).
    4. xi.y feeds lambda_filter.e0 and controller.e0, and lambda_filter.v enters the
       controller below e0: those wires close a loop. lambda_filter.e0_dot lies outside
       it, controller.e0_dot inside, so xi_dot.y crosses xi.y or lambda_filter.v (or
       xi.y and lambda_filter.v cross): 1.
    5. x0_ddot.y reaches the controller above e0, which x0 -> xi -> e0 reaches: with
       x0_ddot below x0, x0_ddot.y crosses x0.y or xi.y; above it, trajectory.xd_ddot
       crosses trajectory.xd and impedance.xa_ddot crosses impedance.xa: 1.
    6. The same with x0_dot, xi_dot and e0_dot: 1.
    7. arm.x_dot's wire to xi_dot.u1 ends above impedance -> x0_dot -> xi_dot.u2. It
       passes impedance below (and crosses that path) or above: then its wire to the
       controller crosses impedance -> x0_ddot -> controller.x0_ddot, or the two wires
       part before impedance and enclose it, and arm.F or force_error.y crosses one: 1.
    """
    diagram = figure1()
    drawing = draw(diagram)
    boxes, _ports, wires = parse(drawing.svg)
    column = {name: x for name, (x, _y, _w, _h) in boxes.items()}
    assert column["x0"] == column["x0_dot"] == column["x0_ddot"]  # what 3, 5 and 6 need
    assert column["xi"] == column["xi_dot"] < column["lambda_filter"] < column["controller"]
    assert column["Fd"] == column["arm"]
    stacked = column["trajectory"] == column["impedance"]  # as drawn now: 14 at least
    pairs = [(a, b) for a, b, _point in crossing_points(wires)]

    def crossing(group: set[frozenset[str]]) -> int:
        return sum(frozenset(pair) in group for pair in pairs)

    def between(these: list[str], those: list[str]) -> set[frozenset[str]]:
        return {frozenset((a, b)) for a in these for b in those if a != b}

    def among(nets: list[str]) -> set[frozenset[str]]:
        return between(nets, nets)

    tj, imp = "trajectory", "impedance"
    paths = ["arm.x", "xi.y", "arm.x_dot", "xi_dot.y", "arm.F", "force_error.y"]
    paths += [f"{imp}.xa_ddot", "x0_ddot.y"]
    sums_in = [f"{tj}.xd", f"{tj}.xd_dot", f"{tj}.xd_ddot"]
    sums_in2 = [f"{imp}.xa", f"{imp}.xa_dot", f"{imp}.xa_ddot"]
    groups = [
        (between(["arm.q"], paths), 3),
        (between(["arm.qd"], paths), 3),
        (between(["arm.F"], ["Fd.y", "force_error.y", f"{imp}.xa_ddot", "x0_ddot.y"]), 1),
        (between(sums_in, sums_in2), 3 if stacked else 2),
        (among(["xi.y", "xi_dot.y", "lambda_filter.v"]), 1),
        (between(["x0_ddot.y"], ["x0.y", "xi.y"]) | among(sums_in[::2]) | among(sums_in2[::2]), 1),
        (
            between(["x0_ddot.y"], ["x0_dot.y", "xi_dot.y"])
            | among(sums_in[1:])
            | among(sums_in2[1:]),
            1,
        ),
        (
            between(
                ["arm.x_dot"], [*sums_in2[1:], "x0_dot.y", "x0_ddot.y", "force_error.y", "arm.F"]
            ),
            1,
        ),
    ]
    for (a, _), (b, _) in itertools.combinations(groups, 2):
        assert not a & b, a & b
    bound = sum(need for _group, need in groups)
    assert bound == FIGURE1_LOWER_BOUND + stacked <= drawing.crossings
    for group, need in groups:
        assert crossing(group) >= need, sorted(map(sorted, group))[:4]


def test_the_generated_diagrams_draw_with_the_crossings_they_need():
    """None: the loop is drawn in its execution order (the delays first), one wire back."""
    counts = {name: wire_crossings(d) for name, d in generated().items()}
    assert counts == {"chain": 0, "loop": 0, "fan_out": 0, "nested": 0}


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
    drawings = [draw(diagram), _draw(diagram, names, None)]
    drawings.append(_draw(diagram, names, None, seed=seed + 1, late_sources=True))
    for drawing in drawings:
        boxes, ports, wires = parse(drawing.svg)
        for title, points in wires:
            assert points[0] == ports[title.split("->")[0].strip()]
            assert points[-1] == ports[title.split("->")[1].strip()]
            for a, b in segments(points):
                assert a[0] == b[0] or a[1] == b[1]
                assert not any(meets_interior(a, b, box) for box in boxes.values()), title
        assert check_wires_share_only_trunks(wires) == junctions(drawing.svg)
        assert drawing.crossings == proper_crossings(wires)
    assert drawings[0].crossings <= drawings[1].crossings  # the second is one draw tries


def test_the_drawing_is_the_same_every_time():
    diagram = figure1()
    assert draw(diagram).svg == draw(diagram).svg
    tangled = load_text(tangle(7), "tangle.yaml").diagram
    assert draw(tangled).svg == draw(tangled).svg


def test_a_loop_through_two_states_goes_back_along_one_wire():
    """figure1_delayed has the arm and the actuation delay in the loop: one lane, not two."""
    path = DIAGRAMS[0].with_name("figure1_delayed.yaml")
    drawing = draw(load_diagram(path, resolve_code=False).diagram)
    assert len(drawing.feedback) == 1
    assert drawing.crossings <= FIGURE1_CROSSINGS


def cpu_seconds(fn, *args) -> float:
    start = time.process_time()
    fn(*args)
    return time.process_time() - start


def test_figure1_draws_quickly():
    """About 0.1 s on the machine this was written on; the bound leaves room for slow CI."""
    diagram = figure1()
    draw(diagram)  # warm
    assert min(cpu_seconds(draw, diagram) for _ in range(2)) < 1.0


def test_a_chain_of_a_thousand_blocks_draws_in_seconds():
    """A big diagram skips the restarts; about 0.2 s here (a ratio test is in test_loading_time)."""
    diagram = load_text(chain(1000), "chain.yaml").diagram
    seconds = cpu_seconds(draw, diagram)
    assert seconds < 5.0, seconds
    assert wire_crossings(diagram) == 0


@pytest.fixture(scope="module")
def fmu_diagrams(tmp_path_factory):
    """The shipped diagrams that run exported FMUs, laid out as the README has them
    (``diagrams/NAME`` naming ``../build/*.fmu``), with the FMUs exported from Figure 1."""
    from blocks.cli.main import main
    from tests.fmu.native_tools import require_c_compiler

    require_c_compiler()  # where none is, the test skips saying so
    folder = tmp_path_factory.mktemp("fmu-diagrams")
    (folder / "diagrams").mkdir()
    source = str(DIAGRAMS[0].with_name("figure1.yaml"))
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(folder)
        assert main(["fmu", "export", source, "arm", "-o", "build/arm.fmu"]) == 0
        name = ["--name", "controller_side", "-o", "build/controller_side.fmu"]
        assert main(["fmu", "export", source, "--without", "arm", *name]) == 0
    diagrams = {}
    for stem in ("figure1_fmu", "figure1_two_fmus"):
        copy = folder / "diagrams" / f"{stem}.yaml"
        copy.write_bytes(DIAGRAMS[0].with_name(f"{stem}.yaml").read_bytes())
        diagrams[stem] = load_diagram(copy, resolve_code=False).diagram
    return diagrams


def test_the_diagrams_of_fmus_keep_every_rule(fmu_diagrams):
    """The two shipped diagrams that the parametrized tests above skip in a fresh checkout
    (their FMUs are not built there), drawn with their FMUs exported."""
    rules = (
        test_no_wire_passes_through_a_box,
        test_no_two_wires_share_a_segment_but_the_trunk_of_one_port,
        test_every_wire_joins_its_two_ports,
        test_the_crossing_count_is_the_one_on_the_picture,
    )
    for diagram in fmu_diagrams.values():
        for rule in rules:
            rule(diagram)
    assert wire_crossings(fmu_diagrams["figure1_fmu"]) <= FIGURE1_CROSSINGS
    assert wire_crossings(fmu_diagrams["figure1_two_fmus"]) <= 9
