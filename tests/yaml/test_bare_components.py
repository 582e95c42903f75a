"""``[a.y[0]]`` is a YAML syntax error; the message says to quote the component."""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = """\
base_step: 0.01
duration: 0.1
blocks:
  src: {type: constant, value: [1.0, 2.0]}
record: [src.y]
plots:
  - title: first
    signals: SIGNALS
"""


def test_a_bare_component_in_a_flow_list_gets_the_hint():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE.replace("SIGNALS", "[src.y[0]]"), "d.yaml")
    assert str(info.value) == (
        "d.yaml:8:20: YAML syntax: did not find expected ',' or ']' (while parsing a flow "
        'sequence that starts at line 8); write a component in quotes, "src.y[0]"'
    )


def test_a_quoted_component_loads():
    loaded = load_text(FILE.replace("SIGNALS", '["src.y[0]"]'), "d.yaml")
    assert loaded.plots[0]["axes"][0]["signals"][0]["component"] == 0
