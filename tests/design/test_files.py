"""A diagram file's parameters followed to the blocks that take them, and values written back
into the file's text where they stand."""

from __future__ import annotations

import pytest

from blocks.design import DesignError
from blocks.design.file_edit import number_text, with_values
from blocks.design.file_parameters import file_parameter
from blocks.diagram_file import load_diagram, load_text

TEXT = """\
base_step: dt                 # s
duration: 1.0
parameters:
  dt: 0.1
  k: 2.0                      # the gain
  pair: 3.0
  twice: 1.5
blocks:
  c:
    type: constant
    value: [pair, 1.0]
  g:
    type: gain
    K: k
    width: 2
  h:
    type: gain
    K: 2 * twice              # computed from it
    width: 2
  s:
    type: sum
    signs: "++"
    width: 2
connections:
  - c.y -> g.u
  - g.y -> s.u1
  - c.y -> h.u
  - h.y -> s.u2
record: [s.y]
"""


@pytest.fixture
def diagram(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(TEXT)
    return path


def test_a_file_parameter_goes_to_every_block_that_takes_it(diagram):
    file = load_diagram(diagram)
    k = file_parameter(file, "k")
    assert [str(t) for t in k.targets] == ["g.K"]
    pair = file_parameter(file, "pair")
    assert [str(t) for t in pair.targets] == ["c.value[0]"]
    assert [str(t) for t in file_parameter(file, "g.K").targets] == ["g.K"]


def test_what_cannot_be_followed_is_refused(diagram):
    file = load_diagram(diagram)
    with pytest.raises(DesignError, match=r"reaches h.K through an expression.*vary h.K instead"):
        file_parameter(file, "twice")
    with pytest.raises(DesignError, match="sets the base step or the duration"):
        file_parameter(file, "dt")
    with pytest.raises(DesignError, match=r"no parameter 'kk'"):
        file_parameter(file, "kk")


def test_values_are_written_where_they_stand_with_the_comments(diagram):
    text = diagram.read_text()
    new = with_values(
        text,
        str(diagram),
        [
            (("parameters", "k"), 2.5),
            (("blocks", "c", "value", 1), -4.0),
            (("blocks", "h", "K"), 3.0),
            (("blocks", "s", "unit"), 1.0),  # not written in the file: a line is added
        ],
    )
    assert "  k: 2.5                      # the gain\n" in new
    assert "value: [pair, -4.0]" in new
    assert "    K: 3.0                    # computed from it\n" in new
    assert "    width: 2\n    unit: 1.0\n" in new
    loaded = load_text(new.replace("    unit: 1.0\n", ""), "d.yaml", folder=diagram.parent)
    assert loaded.parameters["k"] == 2.5
    assert loaded.diagram.blocks["h"].K == 3.0
    assert text.count("\n") + 1 == new.count("\n")  # one line added, none lost


def test_numbers_are_written_to_ten_digits():
    assert number_text(17.785708810649297) == "17.78570881"
    assert number_text(3.0) == "3.0"
    assert number_text(1e-12) == "1e-12"


def test_a_path_that_is_not_there_is_said(diagram):
    with pytest.raises(DesignError, match="no value at blocks.zz.K"):
        with_values(diagram.read_text(), "d.yaml", [(("blocks", "zz", "K"), 1.0)])
