"""The report page of a diagram with subsystems (issue 22, item 6): the top level drawn with
each subsystem a box, the inside of every subsystem a drawing of its own (a ``<template>``
the page's script puts in place on a click), and what each box and wire of each drawing
plots, matched to the recorded signals through the flat diagram. Read back as text here;
the clicks themselves are tested in a browser by test_report_browser.py."""

from __future__ import annotations

import re

import pytest

from blocks.diagram_file import load_diagram, load_text
from blocks.diagram_file.drawing import diagram_svg, draw
from blocks.diagram_file.views import level_diagram
from blocks.engine.diagram import Endpoint
from blocks.report import report_html
from blocks.report import views as report_views
from tests.report.pages import ROOT, check_policy, handler_attributes, page_data, run
from tests.yaml.test_drawing_layout import NESTED

FIGURE1_SUBSYSTEMS = ROOT / "diagrams" / "figure1_subsystems.yaml"


@pytest.fixture(scope="module")
def subsystems_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("figure1_subsystems") / "results"
    code = run("run", FIGURE1_SUBSYSTEMS, "--out", out, "--duration", "0.2", "--engine", "python")
    assert code == 0
    return out


def templates(html: str) -> dict[str, str]:
    """The drawings of the subsystems' insides in the page: path -> SVG."""
    return dict(re.findall(r'<template data-view="([^"]*)">(.*?)</template>', html, re.S))


def test_the_top_level_and_the_controllers_inside_are_drawn(subsystems_run):
    html = report_html(subsystems_run)
    diagram = load_diagram(FIGURE1_SUBSYSTEMS, resolve_code=False).diagram
    top = html.split('<div id="drawing">')[1].split("</div>")[0]
    assert top == diagram_svg(diagram)  # what `blocks show` draws
    assert 'class="block subsystem" data-block="controller"' in top
    assert templates(html) == {"controller": draw(level_diagram(diagram, "controller")).svg}
    views = page_data(html)["views"]
    assert list(views) == ["", "controller"]
    assert views[""]["title"] == "figure1_subsystems" and views[""]["parent"] is None
    assert views[""]["boxes"] == {"controller": "subsystem"}
    inside = views["controller"]
    assert (inside["title"], inside["label"], inside["parent"]) == (
        "controller",
        "adaptive_impedance_controller",
        "",
    )
    assert "A framed box is a subsystem: a click on it opens its inside" in html
    check_policy(html)


def test_each_box_and_wire_plots_the_recorded_signal_it_is(subsystems_run):
    views = page_data(report_html(subsystems_run))["views"]
    top, inside = views[""], views["controller"]
    # the subsystem's box plots its interface output, recorded as controller.Fa
    assert top["plots"]["controller"] == ["controller.Fa"]
    assert top["plots"]["arm"] == ["arm.x", "arm.x_dot", "arm.q", "arm.qd", "arm.F"]
    assert top["wires"]["controller.Fa"] == ["controller.Fa"]
    assert set(top["tinted"]) == {"trajectory", "controller", "arm"}
    # inside, blocks by their scoped names; the interface ports are terminals
    assert inside["plots"]["controller.impedance"] == [
        "controller.impedance.xa",
        "controller.impedance.xa_dot",
    ]
    assert inside["plots"]["controller.force_error"] == []
    assert inside["boxes"]["controller.xd"] == "input"
    assert inside["boxes"]["controller.Fa"] == "output"
    # an input terminal is the outer output that drives it; an output terminal the inner
    # output it is (the adaptive law's Fa, recorded under the interface's name)
    assert inside["plots"]["controller.xd"] == ["trajectory.xd"]
    assert inside["wires"]["controller.xd.xd"] == ["trajectory.xd"]
    assert inside["plots"]["controller.xd_ddot"] == []  # trajectory.xd_ddot is not recorded
    assert inside["plots"]["controller.F"] == ["arm.F"]
    assert inside["plots"]["controller.Fa"] == ["controller.Fa"]
    assert inside["plots"]["controller.adaptive"] == [
        "controller.Fa",
        "controller.adaptive.theta_hat",
    ]
    assert inside["wires"]["controller.adaptive.Fa"] == ["controller.Fa"]
    assert "controller.x0" not in inside["tinted"] and "controller.xi" in inside["tinted"]


NESTED_RECORDING_INSIDE = NESTED.replace(
    "record: [a.z, a.b.c.m.y]", "record: [a.b.h.y, a.b.c.m.y, e.y]"
)


def test_three_levels_each_drawn_inside_its_parent():
    diagram = load_text(NESTED_RECORDING_INSIDE, "nested.yaml").diagram
    names = ["a.b.h.y", "a.b.c.m.y", "e.y"]
    views, notes = report_views.report_views(diagram, names)
    assert [v.path for v in views] == ["", "a", "a.b", "a.b.c"] and notes == []
    data = {v.path: v.data for v in views}
    assert [data[p]["parent"] for p in ("", "a", "a.b", "a.b.c")] == [None, "", "a", "a.b"]
    assert data[""]["boxes"] == {"a": "subsystem"}
    assert data["a"]["boxes"]["a.b"] == "subsystem"
    assert data["a.b"]["boxes"]["a.b.c"] == "subsystem"
    # a.z is the interface output b.y, which is h.y: recorded as a.b.h.y, it is the signal
    # of a's box at the top, of a's output terminal inside a, of b's box port there
    assert data[""]["plots"]["a"] == ["a.b.h.y"]
    assert data["a"]["plots"]["a.z"] == ["a.b.h.y"]
    assert data["a"]["wires"]["a.b.y"] == ["a.b.h.y"]
    # the input terminal of c (three deep) is what drives it: e.y, from the top
    assert data["a.b.c"]["plots"]["a.b.c.v"] == ["e.y"]
    assert data["a.b.c"]["plots"]["a.b.c.m"] == ["a.b.c.m.y"]
    # a box is tinted when something inside it is recorded
    assert "a" in data[""]["tinted"] and "a.b.c" in data["a.b"]["tinted"]
    assert "a.k" not in data["a"]["tinted"]
    # the signals are matched through the flat diagram, as the run matched them
    assert Endpoint("a.b.h", "y") == diagram.hierarchy.find("a").outputs["z"].flat[0]


def test_past_the_cap_the_boxes_do_not_open_and_the_page_says_so(monkeypatch):
    diagram = load_text(NESTED, "nested.yaml").diagram
    monkeypatch.setattr(report_views, "MAX_VIEWS", 2)
    views, notes = report_views.report_views(diagram, ["a.z"])
    assert [v.path for v in views] == ["", "a", "a.b"]
    assert notes == [
        "3 subsystems: the inside of the first 2 is drawn, the boxes of the others "
        "(a.b.c, ...) do not open"
    ]
    assert "a.b.c" not in views[2].data["boxes"]  # drawn as a box, but it does not open


HOSTILE_LABEL = "</template><script>alert(1)</script><img src=x onerror=alert(2)>"


def test_a_subsystems_text_stays_text_in_its_drawing(tmp_path):
    """A subsystem's type (the name of its file's diagram) comes from the folder's copy."""
    component = tmp_path / "component.yaml"
    component.write_text(
        f"name: {HOSTILE_LABEL!r}\ninputs: {{u: g.u}}\noutputs: {{y: g.y}}\n"
        "blocks:\n  g: {type: gain, K: 2}\n"
    )
    diagram = tmp_path / "outer.yaml"
    diagram.write_text(
        "base_step: 0.1\nduration: 0.3\nblocks:\n  c: {type: constant, value: 1}\n"
        "  s: {type: subsystem, file: component.yaml}\n"
        "connections: [c.y -> s.u]\nrecord: [s.y]\n"
    )
    assert run("run", diagram, "--out", tmp_path / "out") == 0
    html = report_html(tmp_path / "out")
    assert "alert(1)" in html and "<script>alert" not in html and "<img src=x" not in html
    assert html.count("<script") == 3 and html.count("</template>") == 1
    assert page_data(html)["views"]["s"]["label"] == HOSTILE_LABEL
    check_policy(html)
    assert handler_attributes(HOSTILE_LABEL) == ["<img onerror>"]  # what the check finds
