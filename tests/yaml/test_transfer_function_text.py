"""A transfer function written as bare text (python-control's habit) gets the literal to use."""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = """\
base_step: 0.01
duration: 0.1
blocks:
  src: {type: constant, value: 1.0}
  plant:
    type: lti
    system: SYSTEM
    dt: 0.01
connections:
  - src.y -> plant.u
"""


def test_bare_text_in_s_points_to_the_tf_literal():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE.replace("SYSTEM", '"1/(s + 1)"'), "d.yaml")
    assert str(info.value) == (
        "d.yaml:7:13: block 'plant' parameter 'system': undefined name 's' in '1/(s + 1)'; "
        'a transfer function of s is written {tf: "1/(s + 1)"}'
    )


def test_the_literal_loads():
    loaded = load_text(FILE.replace("SYSTEM", '{tf: "1/(s + 1)"}'), "d.yaml")
    assert loaded.diagram.block("plant").system.dt == 0


def test_other_undefined_names_get_no_such_hint():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE.replace("SYSTEM", '"1/(q + 1)"'), "d.yaml")
    assert "transfer function" not in str(info.value)
