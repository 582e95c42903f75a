"""A number written where a block takes text reaches the block as text, which judges it.

``--set error.signs=5`` used to fail inside the constructor with "TypeError: 'int' object is
not iterable"; a constant axis of a trajectory may be written as a plain number.
"""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = """\
base_step: 0.01
duration: 0.1
blocks:
  a: {type: constant, value: 1.0}
  b: {type: constant, value: 2.0}
  e: {type: sum, signs: "+-"}
  path: {type: trajectory, xd: ["0.5", "0.1*sin(t)"]}
connections:
  - a.y -> e.u1
  - b.y -> e.u2
"""


def test_a_number_for_signs_is_judged_by_the_block():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE, "d.yaml", overrides={"e.signs": "5"})
    assert str(info.value) == (
        "--set e.signs=5: block 'e': sum: signs must be a string of + and -, got '5'"
    )


def test_a_constant_axis_may_be_a_number():
    loaded = load_text(FILE.replace('xd: ["0.5",', "xd: [0.5,"), "d.yaml")
    assert loaded.diagram.block("path").xd[0] == "0.5"
