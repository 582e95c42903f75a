"""Names a newcomer writes: other tools' block types, and names in the wrong case."""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

BASE = """\
base_step: 0.01
duration: 1
parameters:
  Kp: 3
blocks:
  c: {type: constant, value: Kp}
  g: {type: TYPE}
connections:
  - c.y -> g.u
record: [g.y]
"""


def one_error(text: str, **options) -> str:
    with pytest.raises(DiagramFileError) as info:
        load_text(text, "d.yaml", **options)
    (error,) = info.value.errors
    return str(error)


@pytest.mark.parametrize(
    ("written", "meant"),
    [
        ("TransferFcn", "transfer_fcn"),
        ("Transfer-Function", "transfer_fcn"),
        ("state-space", "lti"),
        ("zoh", "zero_order_hold"),
    ],
)
def test_another_tool_s_block_type_is_answered_with_ours(written, meant):
    message = one_error(BASE.replace("TYPE", written))
    assert f"unknown block type {written!r}; the block type that does it is {meant!r}" in message


def test_a_type_in_the_wrong_case_is_found():
    assert "did you mean gain?" in one_error(BASE.replace("TYPE", "Gain"))


def test_set_finds_a_parameter_in_another_case():
    message = one_error(BASE.replace("TYPE", "gain"), overrides={"kp": "4"})
    assert "no parameter called 'kp'; did you mean Kp?" in message


def test_the_drawing_shows_the_signs_of_a_sum():
    from blocks.diagram_file.drawing import diagram_svg

    text = BASE.replace("TYPE", "sum, signs: '+-'").replace("c.y -> g.u", "c.y -> g.u1")
    text = text.replace("record: [g.y]", "record: [g.y]\n").replace(
        "connections:\n", "connections:\n  - c.y -> g.u2\n"
    )
    svg = diagram_svg(load_text(text, "d.yaml").diagram)
    assert '<tspan font-weight="bold">+</tspan> u1' in svg
    assert '<tspan font-weight="bold">\u2212</tspan> u2' in svg
