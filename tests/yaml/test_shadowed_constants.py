"""A parameter may take a constant's name (``tau: 0.5``): below it the name means the parameter."""

from __future__ import annotations

import math

from blocks.diagram_file import load_text

TEXT = """\
base_step: 0.01
duration: 1
parameters:
  before: tau
  tau: 0.5
  pole: 1 / tau
  e: 2
blocks:
  c: {type: constant, value: pole}
  g: {type: gain, K: e * before}
connections:
  - c.y -> g.u
record: [g.y]
"""


def test_a_parameter_hides_the_constant_below_its_definition_with_a_warning():
    loaded = load_text(TEXT, "d.yaml")
    assert loaded.parameters["before"] == math.tau  # above: still the constant
    assert loaded.diagram.blocks["c"].value == 2.0  # 1 / 0.5
    k = loaded.diagram.blocks["g"].K
    assert k == 2 * math.tau
    assert loaded.warnings == [
        "d.yaml:5:8: warning: parameter 'tau' hides the constant tau (= 6.28319) in the "
        "expressions below it",
        "d.yaml:7:6: warning: parameter 'e' hides the constant e (= 2.71828) in the "
        "expressions below it",
    ]


def test_set_replaces_a_shadowing_parameter():
    loaded = load_text(TEXT, "d.yaml", overrides={"tau": "0.25"})
    assert loaded.diagram.blocks["c"].value == 4.0
