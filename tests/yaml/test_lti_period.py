"""An ``lti`` block's dt that is not a positive number is reported at the dt line in plain words."""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = """\
base_step: 0.001
duration: 0.01
blocks:
  plant:
    type: lti
    system: {tf: {num: [1], den: [1, 1]}}
    dt: DT
  src: {type: constant, value: 1.0}
connections:
  - src.y -> plant.u
"""


@pytest.mark.parametrize(
    ("dt", "message"),
    [
        ("-1", "block 'plant': lti: dt must be a positive number of seconds"),
        ("0", "block 'plant': lti: dt must be a positive number of seconds"),
        (".inf", "block 'plant': lti: dt must be a positive number of seconds"),
        ("[1, 2]", "block 'plant' parameter 'dt': must be one number, got [1, 2]"),
    ],
)
def test_a_bad_period_is_named(dt, message):
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE.replace("DT", dt), "d.yaml")
    (line,) = str(info.value).splitlines()
    assert line.startswith(f"d.yaml:7:9: {message}")
    assert "ValueError" not in line and "TypeError" not in line


def test_a_good_period_loads():
    assert load_text(FILE.replace("DT", "0.002"), "d.yaml").diagram.block("plant").dt == 0.002


LITERAL = """\
base_step: 0.001
blocks:
  plant: {type: lti, dt: 0.01, system: {FORM, dt: DT}}
  src: {type: constant, value: 1.0}
connections: [src.y -> plant.u]
"""
FORMS = {
    "tf text": 'tf: "1/z"',
    "tf": "tf: {num: [1], den: [1, -0.5]}",
    "ss": "ss: {A: [[0.5]], B: [[1]], C: [[1]], D: [[0]]}",
    "zpk": "zpk: {zeros: [], poles: [0.5], gain: 1}",
}


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("dt", ["-1", "-.inf", ".inf", ".nan", "[1]", "[]", "{x: 1}", "'-1'"])
def test_a_literals_bad_period_is_located_at_its_dt(form, dt):
    """``{tf: "1/z", dt: -1}`` was a ValueError traceback from python-control."""
    text = LITERAL.replace("FORM", FORMS[form]).replace("DT", dt)
    with pytest.raises(DiagramFileError) as info:
        load_text(text, "d.yaml")
    (line,) = str(info.value).splitlines()
    column = text.splitlines()[2].index("dt: " + dt) + 5
    assert line.startswith(f"d.yaml:3:{column}: block 'plant' parameter 'system': "), line
    assert "dt must be a positive, finite number of seconds (the period of a discrete" in line
    assert "or 0 for a continuous system" in line


@pytest.mark.parametrize("dt", ["0.01", "0", "true"])
def test_a_literals_good_period_is_taken(dt):
    text = LITERAL.replace("FORM", FORMS["tf"]).replace("DT", dt)
    plant = load_text(text, "d.yaml").diagram.block("plant")
    assert plant.dt == 0.01
