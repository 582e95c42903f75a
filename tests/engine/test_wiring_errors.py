"""Every wiring mistake is refused with a message that names the block and the port."""

import pytest

from blocks import Diagram, Simulator
from blocks.diagram_file import DiagramFileError, load_text
from blocks.errors import DiagramError, UnconnectedInputsError, WiringError
from blocks.library import Constant, Gain, Sum


def diagram() -> Diagram:
    d = Diagram()
    d.add("src", Constant([1.0, 2.0]))
    d.add("gain", Gain(2.0, width=2))
    d.add("add", Sum("++", width=3))
    return d


def test_unknown_block():
    with pytest.raises(WiringError, match="no block called 'gian'; blocks are src, gain, add"):
        diagram().connect("src.y", "gian.u")


def test_unknown_port_lists_the_ports_of_the_block():
    with pytest.raises(WiringError) as info:
        diagram().connect("src.y", "gain.x")
    assert str(info.value) == (
        "block 'gain': block type 'gain' has no input port 'x'; its inputs are u (2)"
    )
    assert (info.value.block, info.value.port) == ("gain", "x")
    with pytest.raises(WiringError, match="has no output port 'out'; its outputs are y"):
        diagram().connect("src.out", "gain.u")


def test_an_output_is_not_an_input():
    with pytest.raises(WiringError, match="has no input port 'y'"):
        diagram().connect("src.y", "gain.y")


def test_width_mismatch_names_both_ports_and_both_widths():
    with pytest.raises(WiringError) as info:
        diagram().connect("src.y", "add.u1")
    assert str(info.value) == ("cannot connect src.y (width 2) to add.u1 (width 3): widths differ")
    assert (info.value.block, info.value.port) == ("add", "u1")


def test_port_driven_twice_names_both_drivers():
    d = diagram()
    d.add("other", Constant([0.0, 0.0]))
    d.connect("src.y", "gain.u")
    with pytest.raises(WiringError, match=r"input gain.u is driven twice: by src.y and by other.y"):
        d.connect("other.y", "gain.u")


def test_unconnected_input_is_named_when_compiling():
    d = diagram()
    d.connect("src.y", "gain.u")
    with pytest.raises(WiringError) as info:
        Simulator(d, base_step=0.1)
    assert str(info.value) == (
        "input add.u1 (width 3) is not connected\ninput add.u2 (width 3) is not connected"
    )
    assert (info.value.block, info.value.port) == ("add", "u1")


def test_malformed_endpoint_and_names():
    d = diagram()
    with pytest.raises(WiringError, match="'src' is not of the form block.port"):
        d.connect("src", "gain.u")
    with pytest.raises(DiagramError, match="already a block called 'src'"):
        d.add("src", Constant(1.0))
    with pytest.raises(DiagramError, match="is not an identifier"):
        d.add("my block", Constant(1.0))
    with pytest.raises(DiagramError, match="is a int, not a Block"):
        d.add("x", 3)


def test_every_unconnected_input_is_named_at_once():
    """Three inputs in two blocks: the first alone was named, one fix at a time."""
    d = diagram()
    d.connect("src.y", "gain.u")
    d.add("other", Gain(1.0))
    with pytest.raises(UnconnectedInputsError) as info:
        Simulator(d, base_step=0.1)
    assert str(info.value).splitlines() == [
        "input add.u1 (width 3) is not connected",
        "input add.u2 (width 3) is not connected",
        "input other.u (width 1) is not connected",
    ]
    assert info.value.inputs == [("add", "u1"), ("add", "u2"), ("other", "u")]
    assert (info.value.block, info.value.port) == ("add", "u1")
    assert isinstance(info.value, WiringError)


def test_every_unconnected_input_is_located_in_a_diagram_file():
    text = """\
base_step: 0.1
blocks:
  src: {type: constant, value: 1}
  add: {type: sum, signs: "+++"}
  g: {type: gain}
connections: [src.y -> add.u2]
"""
    with pytest.raises(DiagramFileError) as info:
        load_text(text, "d.yaml")
    assert str(info.value).splitlines() == [
        "d.yaml:4:3: input add.u1 (width 1) is not connected",
        "d.yaml:4:3: input add.u3 (width 1) is not connected",
        "d.yaml:5:3: input g.u (width 1) is not connected",
    ]
    assert [(e.block, e.port) for e in info.value.errors] == [
        ("add", "u1"),
        ("add", "u3"),
        ("g", "u"),
    ]
