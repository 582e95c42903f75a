"""A constructor that refuses the one parameter given is reported at that parameter's line."""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = """\
base_step: 0.1
duration: 1.0
blocks:
  b:
    type: mux
    widths: 3
"""


def test_the_only_parameter_given_is_the_one_pointed_at():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE, "d.yaml")
    assert str(info.value) == (
        "d.yaml:6:13: block 'b' (mux) cannot be built from its parameter 'widths': "
        "TypeError: 'int' object is not iterable"
    )


def test_with_several_parameters_the_block_is_pointed_at():
    text = FILE.replace("type: mux", "type: constant").replace(
        "widths: 3", "value: {a: 1}\n    unit: m"
    )
    with pytest.raises(DiagramFileError) as info:
        load_text(text, "d.yaml")
    assert str(info.value).startswith("d.yaml:4:3: block 'b' (constant) cannot be built: ")
