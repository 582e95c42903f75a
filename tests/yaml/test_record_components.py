"""Recording one component (``a.y[0]``) is refused with the reason: ports are kept whole."""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = """\
base_step: 0.01
duration: 0.1
blocks:
  src: {type: constant, value: [1.0, 2.0]}
record: ["src.y[0]"]
"""


def test_a_component_in_record_is_explained():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE, "d.yaml")
    assert str(info.value) == (
        "d.yaml:5:9: 'record': record is a list of whole output ports block.port "
        "(no [i]: every component is kept), or a mapping with signals and dt"
    )
