"""A parameter that uses one defined below it says so (in the file and through --set)."""

from __future__ import annotations

import textwrap

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = textwrap.dedent(
    """\
    base_step: 0.01
    duration: 0.1
    parameters:
      Kp: 2 * Kd
      Kd: 3.0
    blocks:
      g: {type: gain, K: Kp}
      c: {type: constant, value: Kd}
    connections:
      - c.y -> g.u
    """
)


def errors_of(text: str, **options) -> list[str]:
    with pytest.raises(DiagramFileError) as info:
        load_text(text, "d.yaml", **options)
    return str(info.value).splitlines()


def test_a_parameter_defined_below_is_named_as_such():
    assert errors_of(FILE) == [
        "d.yaml:4:7: parameter 'Kp': undefined name 'Kd' in '2 * Kd' ('Kd' is defined below "
        "'Kp': a parameter sees only the parameters above it)"
    ]


def test_an_override_using_a_later_parameter_is_named_as_such():
    text = FILE.replace("Kp: 2 * Kd", "Kp: 1.0")
    assert errors_of(text, overrides={"Kp": "2*Kd"}) == [
        "--set Kp=2*Kd: parameter 'Kp': undefined name 'Kd' in '2*Kd' ('Kd' is defined below "
        "'Kp': a parameter sees only the parameters above it)"
    ]


def test_an_override_using_an_earlier_parameter_works():
    text = FILE.replace("Kp: 2 * Kd", "Kp: 1.0")
    loaded = load_text(text, "d.yaml", overrides={"Kd": "Kp/10"})
    assert loaded.parameters["Kd"] == pytest.approx(0.1)


def test_a_truly_unknown_name_keeps_the_plain_message():
    assert errors_of(FILE.replace("2 * Kd", "2 * Kx")) == [
        "d.yaml:4:7: parameter 'Kp': undefined name 'Kx' in '2 * Kx'"
    ]
