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


@pytest.mark.parametrize("dt", ["-1", "0", "[1, 2]", ".inf"])
def test_a_bad_period_is_named(dt):
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE.replace("DT", dt), "d.yaml")
    (line,) = str(info.value).splitlines()
    assert line.startswith(
        "d.yaml:7:9: block 'plant': lti: dt must be a positive number of seconds"
    )
    assert "ValueError" not in line and "TypeError" not in line


def test_a_good_period_loads():
    assert load_text(FILE.replace("DT", "0.002"), "d.yaml").diagram.block("plant").dt == 0.002
