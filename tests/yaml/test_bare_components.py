"""Usual YAML syntax slips get a hint: a bare ``[a.y[0]]``, a tab in the indentation."""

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


def test_a_tab_in_the_indentation_gets_the_hint():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE.replace("  src:", "\tsrc:"), "d.yaml")
    assert str(info.value).endswith("; the line is indented with a tab: YAML indents with spaces")
    assert str(info.value).startswith("d.yaml:4:1: YAML syntax: ")
