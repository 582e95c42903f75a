"""The ``fmu`` block from a diagram file: lists and mappings of variable names are literal text."""

from __future__ import annotations

import math

import pytest

from blocks.diagram_file import DiagramFileError, load_text
from blocks.engine import Simulator

TEXT = """
name: lag_in_yaml
base_step: 0.01
duration: 0.5
parameters:
  T_lag: 0.25
blocks:
  u: {{type: constant, value: 1.0}}
  lag:
    type: fmu
    path: {path}
    dt: 0.01
    inputs: [u]
    outputs: {{both: [y, e]}}
    start_values: {{T: T_lag, k: 2 * 1.0}}
connections:
  - u.y -> lag.u
record: [lag.both]
"""


def test_a_diagram_file_maps_ports_and_start_values(lag_fmu):
    loaded = load_text(TEXT.format(path=lag_fmu))
    block = loaded.diagram.blocks["lag"]
    assert [(p.name, p.width) for p in block.output_ports] == [("both", 2)]
    results = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    y = results["lag.both"][:, 0]
    assert abs(y[-1] - 2.0 * (1.0 - math.exp(-0.5 / 0.25))) < 1e-12


def test_an_unknown_variable_is_reported_at_its_block_in_the_file(lag_fmu):
    text = TEXT.format(path=lag_fmu).replace("outputs: {both: [y, e]}", "outputs: [yy]")
    with pytest.raises(
        DiagramFileError,
        match=r"<diagram>:9:3: block 'lag': FMU lag.fmu: has no "
        r"variable 'yy'.*did you mean y",
    ):
        load_text(text)
