"""What the drawing of a diagram with subsystems shows (issue 22, item 6), and `blocks show`'s
text of it: the top level with each subsystem a box labelled by its type, a tree of the
subsystems, ``--expand NAME`` and ``--depth N`` opening them in place. The rules every
drawing keeps (no wire through a box, one tree per port, crossings counted) are checked on
these drawings by tests/yaml/test_drawing_layout.py."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram, load_text
from blocks.diagram_file.drawing import diagram_svg, draw
from blocks.diagram_file.views import InterfaceTerminal, drawn_diagram, level_diagram
from blocks.errors import DiagramError
from tests.yaml.test_drawing_layout import NESTED, SVG, parse

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"


def loaded(stem: str):
    return load_diagram(DIAGRAMS / f"{stem}.yaml", resolve_code=False).diagram


def subsystem_boxes(svg: str) -> dict[str, str]:
    """Each subsystem's box in the SVG: name -> the type it is labelled with."""
    root = ET.fromstring(svg)
    return {
        r.get("data-block"): r.get("data-type")
        for r in root.iter(f"{SVG}rect")
        if "subsystem" in (r.get("class") or "").split()
    }


def box_texts(svg: str) -> list[str]:
    return [t.text or "" for t in ET.fromstring(svg).iter(f"{SVG}text")]


def test_the_top_level_is_drawn_with_the_controller_a_box_of_its_type():
    svg = diagram_svg(loaded("figure1_subsystems"))
    boxes, ports, wires = parse(svg)
    assert set(boxes) == {"trajectory", "controller", "arm"}
    assert subsystem_boxes(svg) == {"controller": "adaptive_impedance_controller"}
    assert "adaptive_impedance_controller" in box_texts(svg)
    # the wires are those written at the top level, to and from the interface
    assert sorted(title for title, _ in wires) == sorted(
        [f"trajectory.{p} -> controller.{p}" for p in ("xd", "xd_dot", "xd_ddot")]
        + [f"arm.{p} -> controller.{p}" for p in ("x", "x_dot", "q", "qd", "F")]
        + ["controller.Fa -> arm.Fa"]
    )
    assert "controller.Fa" in ports and "controller.xd" in ports


def test_expand_opens_the_controller_in_place_as_figure1_written_flat():
    flat = loaded("figure1")
    opened = drawn_diagram(loaded("figure1_subsystems"), ["controller"])
    inside = {n.removeprefix("controller.") for n in opened.blocks if n.startswith("controller.")}
    # figure1.yaml's Fd and controller are the component's desired_force and adaptive
    written = set(flat.blocks) - {"trajectory", "arm", "recorder", "Fd", "controller"}
    assert inside == written | {"desired_force", "adaptive"}
    assert len(opened.connections) == len(
        [c for c in flat.connections if c.target.block != "recorder"]
    )
    assert not subsystem_boxes(draw(opened).svg)


def test_opening_every_level_draws_the_flat_diagram():
    diagram = load_text(NESTED, "nested.yaml").diagram
    assert draw(drawn_diagram(diagram, depth=3)).svg == draw(diagram).svg
    assert draw(drawn_diagram(diagram, ["a.b.c"])).svg == draw(diagram).svg


def test_depth_and_expand_open_levels_and_the_levels_around_them():
    diagram = load_text(NESTED, "nested.yaml").diagram

    def shown(**options):
        drawn = drawn_diagram(diagram, **options)
        return sorted(drawn.blocks), subsystem_boxes(draw(drawn).svg)

    assert shown() == (["a", "d", "e", "r"], {"a": "subsystem"})
    assert shown(depth=1) == (["a.b", "a.k", "a.s", "d", "e", "r"], {"a.b": "subsystem"})
    blocks, boxes = shown(expand=["a.b"])  # a is opened with it
    assert blocks == ["a.b.c", "a.b.g", "a.b.h", "a.k", "a.s", "d", "e", "r"]
    assert boxes == {"a.b.c": "subsystem"}
    assert shown(expand=["a.b"]) == shown(depth=2)
    # the wires through the borders are joined: a.u feeds a.k and, inside b, c's m and g
    drawn = drawn_diagram(diagram, depth=3)
    assert sorted(str(c.target) for c in drawn.connections if str(c.source) == "e.y") == [
        "a.b.c.m.u",
        "a.b.g.u",
        "a.k.u",
    ]


def test_a_diagram_written_flat_is_drawn_as_it_always_was():
    for stem in ("figure1", "pid_lookup", "figure1_continuous"):
        diagram = loaded(stem)
        assert drawn_diagram(diagram) is diagram
        assert diagram_svg(diagram) == draw(diagram).svg
    with pytest.raises(DiagramError, match="has no subsystems"):
        drawn_diagram(loaded("figure1"), ["controller"])


def test_expand_names_a_subsystem_that_is_there():
    diagram = loaded("figure1_two_arms")
    with pytest.raises(DiagramError, match="no subsystem 'arm'.*its subsystems are soft, stiff"):
        drawn_diagram(diagram, ["arm"])
    with pytest.raises(DiagramError, match="no subsystem 'soft.impedance'"):
        drawn_diagram(diagram, ["soft.impedance"])  # a block, not a subsystem


def show(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["show", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_show_prints_the_tree_and_draws_the_top_level(tmp_path, capsys):
    svg = tmp_path / "f.svg"
    code, out, _ = show(capsys, str(DIAGRAMS / "figure1_subsystems.yaml"), "--svg", str(svg))
    assert code == 0
    tree = out[out.index("subsystems of figure1_subsystems:") :].splitlines()
    assert tree[1].startswith("└── controller: adaptive_impedance_controller, 10 blocks   [")
    assert tree[1].endswith("figure1_subsystems.yaml:24:3]")
    assert tree[2].strip().startswith("in: xd [2] m, xd_dot [2] m/s")
    assert tree[3].strip() == "out: Fa [2] N"
    assert "drawing: 4 wire crossings (the top level, each subsystem a box" in out
    assert svg.read_text() == diagram_svg(loaded("figure1_subsystems"))


def test_show_draws_inside_with_expand_and_depth(tmp_path, capsys):
    path = tmp_path / "nested.yaml"
    path.write_text(NESTED)
    svg = tmp_path / "n.svg"
    code, out, _ = show(capsys, str(path), "--svg", str(svg), "--expand", "a.b")
    assert code == 0
    assert "(subsystems drawn as boxes: a.b.c)" in out
    assert set(subsystem_boxes(svg.read_text())) == {"a.b.c"}
    lines = out[out.index("subsystems of nested:") :].splitlines()
    assert [line.split(":")[0] for line in lines if "──" in line] == [
        "└── a",
        "    └── a.b",
        "        └── a.b.c",
    ]
    code, out, _ = show(capsys, str(path), "--svg", str(svg), "--depth", "3")
    assert code == 0 and "(every subsystem opened)" in out
    assert subsystem_boxes(svg.read_text()) == {}


def test_show_refuses_a_wrong_expand_or_depth(tmp_path, capsys):
    path = str(DIAGRAMS / "figure1_subsystems.yaml")
    svg = str(tmp_path / "x.svg")
    code, _, err = show(capsys, path, "--svg", svg, "--expand", "controler")
    assert code == 2
    assert err.strip() == (
        "blocks show: error: --expand controler: no subsystem 'controler' in "
        "'figure1_subsystems'; its subsystems are controller"
    )
    assert main(["show", path, "--svg", svg, "--depth", "-1"]) == 2
    assert "expected a whole number, 0 or more" in capsys.readouterr().err
    assert not (tmp_path / "x.svg").exists()


def test_the_inside_of_a_subsystem_alone_its_ports_terminals():
    diagram = loaded("figure1_subsystems")
    inside = level_diagram(diagram, "controller")
    node = diagram.hierarchy.find("controller")
    terminals = {n: b for n, b in inside.blocks.items() if isinstance(b, InterfaceTerminal)}
    assert sorted(n for n in inside.blocks if n not in terminals) == sorted(node.blocks)
    assert list(terminals) == [f"controller.{p}" for p in (*node.inputs, *node.outputs)]
    assert terminals["controller.xd"].caption == "input of controller"
    assert terminals["controller.Fa"].caption == "output of controller"
    # the wires written inside, and one from each input terminal to every inner input the
    # port drives (x_dot drives two), one into each output terminal
    fed = sorted(str(c.target) for c in inside.connections if c.source.block == "controller.x_dot")
    assert fed == ["controller.adaptive.x_dot", "controller.xi_dot.u1"]
    assert [str(c) for c in inside.connections if c.target.block == "controller.Fa"] == [
        "controller.adaptive.Fa -> controller.Fa.Fa"
    ]
    written = {str(c) for c in node.connections}
    assert written == {
        str(c)
        for c in inside.connections
        if c.source.block not in terminals and c.target.block not in terminals
    }
    # an output drawn on the right: after what feeds it
    drawing = draw(inside)
    assert drawing.boxes["controller.Fa"][0] > drawing.boxes["controller.adaptive"][0]
    assert not drawing.feedback


def test_inside_a_level_its_subsystems_are_boxes_and_names_do_not_clash():
    diagram = load_text(NESTED, "nested.yaml").diagram
    inside = level_diagram(diagram, "a.b")
    assert sorted(inside.blocks) == ["a.b.c", "a.b.g", "a.b.h", "a.b.u", "a.b.y"]
    assert subsystem_boxes(draw(inside).svg) == {"a.b.c": "subsystem"}
    clash = load_text(
        "base_step: 1\nduration: 1\nblocks:\n  c: {type: constant, value: 1}\n"
        "  s:\n    type: subsystem\n    inputs: {u: u.u}\n    outputs: {u: u.y}\n"
        "    blocks:\n      u: {type: gain, K: 2}\nconnections: [c.y -> s.u]\n",
        "clash.yaml",
    ).diagram
    assert sorted(level_diagram(clash, "s").blocks) == ["s.u", "s.u_input", "s.u_output"]
    with pytest.raises(DiagramError, match="no subsystem 'c' in .*its subsystems are s"):
        level_diagram(clash, "c")
