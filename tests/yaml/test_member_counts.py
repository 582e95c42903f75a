"""Parameters with different numbers of members are reported where the odd one is written."""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = """\
base_step: 0.01
duration: 0.1
parameters:
  a: {members: [1.0, 2.0]}
  b: {members: [1.0, 2.0, 3.0]}
blocks:
  src: {type: constant, value: a}
  g: {type: gain, K: b}
connections:
  - src.y -> g.u
"""


def test_a_count_that_differs_is_located():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE, "d.yaml")
    assert str(info.value) == (
        "d.yaml:5:6: parameter 'b' has 3 members, but 'a' has 2: every members value of a "
        "diagram has the same count"
    )


def test_an_override_that_differs_is_located_at_the_option():
    same = FILE.replace("[1.0, 2.0, 3.0]", "[3.0, 4.0]")
    assert load_text(same, "d.yaml").parameters["b"].values == [3.0, 4.0]
    with pytest.raises(DiagramFileError) as info:
        load_text(same, "d.yaml", overrides={"b": "{members: [1, 2, 3]}"})
    assert str(info.value).startswith(
        "--set b={members: [1, 2, 3]}: parameter 'b' has 3 members, but 'a' has 2"
    )
