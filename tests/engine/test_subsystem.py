"""Subsystems in Python: a Diagram as a block, flattened before it runs, its hierarchy kept."""

from __future__ import annotations

import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.engine.diagram import Endpoint
from blocks.engine.subsystem import MAX_DEPTH, Subsystem, find_block, flatten
from blocks.errors import DiagramError, UnconnectedInputsError, WiringError
from blocks.library import Constant, Gain, Sum, UnitDelay


def doubler() -> Subsystem:
    """y = 2 u: one gain inside."""
    inner = Diagram("doubler")
    inner.add("g", Gain(2.0))
    return Subsystem(inner, inputs={"u": "g.u"}, outputs={"y": "g.y"}, units={"y": "m"})


def nested(depth: int) -> Subsystem:
    """y = 2^depth u: a doubler in a doubler in ... ``depth`` levels."""
    sub = doubler()
    for _ in range(depth - 1):
        level = Diagram("level")
        level.add("inner", sub)
        level.add("g", Gain(2.0))
        level.connect("inner.y", "g.u")
        sub = Subsystem(level, inputs={"u": "inner.u"}, outputs={"y": "g.y"})
    return sub


def test_a_subsystem_runs_as_its_blocks_would_written_flat():
    d = Diagram("top")
    d.add("c", Constant(3.0))
    d.add("twice", doubler())
    d.add("after", Gain(5.0))
    d.connect("c.y", "twice.u")
    d.connect("twice.y", "after.u")
    d.record("after.y", "twice.y", "twice.g.y")
    results = Simulator(d, base_step=0.1).run(0.3)
    assert np.all(results["after.y"] == 30.0)
    assert np.all(results["twice.y"] == 6.0) and np.all(results["twice.g.y"] == 6.0)
    assert results.metadata["units"]["twice.y"] == "m"  # the unit the interface declares


def test_three_levels_deep_flatten_to_scoped_names_and_keep_the_hierarchy():
    d = Diagram("top")
    d.add("c", Constant(1.0))
    d.add("s", nested(3))
    d.connect("c.y", "s.u")
    d.record("s.y", "s.inner.inner.g.y")
    flat = flatten(d)
    assert list(flat.blocks) == ["c", "s.inner.inner.g", "s.inner.g", "s.g", "recorder"]
    assert [str(c) for c in flat.connections[:3]] == [
        "s.inner.inner.g.y -> s.inner.g.u",
        "s.inner.g.y -> s.g.u",
        "c.y -> s.inner.inner.g.u",
    ]
    top = flat.hierarchy
    assert top.path == "" and top.blocks == ["c", "recorder"]
    level = top.find("s.inner")
    assert level.path == "s.inner" and level.blocks == ["s.inner.g"]
    assert level.inputs["u"].flat == (Endpoint("s.inner.inner.g", "u"),)
    assert level.outputs["y"].flat == (Endpoint("s.inner.g", "y"),)
    assert sorted(top.all_blocks()) == sorted(flat.blocks)
    assert top.owner_of("s.inner.inner.g").path == "s.inner.inner"
    assert level.diagram is d.blocks["s"].diagram.blocks["inner"].diagram  # as written
    assert isinstance(find_block(flat, "s.inner"), Subsystem)  # an instance, by its path
    results = Simulator(d, base_step=1.0).run(1.0)
    assert np.all(results["s.y"] == 8.0) and np.all(results["s.inner.inner.g.y"] == 2.0)


def test_an_input_drives_several_inner_inputs():
    inner = Diagram("sum")
    inner.add("add", Sum("++"))
    sub = Subsystem(inner, inputs={"u": ["add.u1", "add.u2"]}, outputs={"y": "add.y"})
    d = Diagram()
    d.add("c", Constant(1.5))
    d.add("s", sub)
    d.connect("c.y", "s.u")
    d.record("s.y")
    assert np.all(Simulator(d, base_step=1.0).run(1.0)["s.y"] == 3.0)


def test_a_loop_through_a_border_is_refused_with_scoped_names():
    d = Diagram()
    d.add("s", doubler())
    d.add("back", Gain(1.0))
    d.connect("s.y", "back.u")
    d.connect("back.y", "s.u")
    with pytest.raises(DiagramError, match=r"s\.g\.u -> s\.g\.y -> back\.u -> back\.y"):
        Simulator(d, base_step=1.0)
    d2 = Diagram()  # a delay breaks it
    d2.add("s", doubler())
    d2.add("back", UnitDelay(dt=1.0))
    d2.connect("s.y", "back.u")
    d2.connect("back.y", "s.u")
    Simulator(d2, base_step=1.0)


def test_an_unconnected_input_inside_is_named_by_its_scoped_name():
    inner = Diagram()
    inner.add("add", Sum("++"))
    sub = Subsystem(inner, inputs={"u": "add.u1"}, outputs={"y": "add.y"})
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("s", sub)
    d.connect("c.y", "s.u")
    with pytest.raises(UnconnectedInputsError, match=r"input s\.add\.u2 \(width 1\)"):
        d.check()


@pytest.mark.parametrize(
    ("inputs", "outputs", "message"),
    [
        ({"u": "g.x"}, {"y": "g.y"}, "has no input port 'x'"),
        ({"u": "h.u"}, {"y": "g.y"}, "no block called 'h'"),
        ({"u": "g.u"}, {"y": "g.u"}, "has no output port 'u'"),
        ({"u": []}, {"y": "g.y"}, "drives no inner input"),
        ({"u": ["g.u", "g.u"]}, {"y": "g.y"}, "lists g.u twice"),
        ({"u": "g"}, {"y": "g.y"}, "is not of the form block.port"),
    ],
)
def test_a_wrong_interface_is_refused(inputs, outputs, message):
    inner = Diagram()
    inner.add("g", Gain(2.0))
    with pytest.raises(WiringError, match=message):
        Subsystem(inner, inputs=inputs, outputs=outputs)


def test_inner_inputs_of_different_widths_or_driven_already_are_refused():
    inner = Diagram()
    inner.add("a", Gain(1.0, width=2))
    inner.add("b", Gain(1.0))
    inner.add("c", Constant(1.0))
    inner.connect("c.y", "b.u")
    with pytest.raises(WiringError, match=r"a\.u \(width 2\), b\.u \(width 1\)|driven by c\.y"):
        Subsystem(inner, inputs={"u": ["a.u", "b.u"]}, outputs={})
    with pytest.raises(WiringError, match=r"b\.u is driven by c\.y already"):
        Subsystem(inner, inputs={"u": "b.u"}, outputs={})


def test_the_width_mismatch_across_the_border_is_the_wire_s():
    d = Diagram()
    d.add("c", Constant([1.0, 2.0]))
    d.add("s", doubler())
    with pytest.raises(WiringError, match=r"c\.y \(width 2\) to s\.u \(width 1\): widths differ"):
        d.connect("c.y", "s.u")


def test_a_subsystem_records_nothing_itself():
    inner = Diagram()
    inner.add("g", Gain(2.0))
    inner.record("g.y")
    with pytest.raises(DiagramError, match="records signals itself"):
        Subsystem(inner, inputs={"u": "g.u"}, outputs={"y": "g.y"})


def test_a_wire_cannot_reach_inside_a_subsystem_but_a_record_can():
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("s", doubler())
    with pytest.raises(WiringError, match="no block called 's.g'"):
        d.connect("c.y", "s.g.u")
    d.connect("c.y", "s.u")
    with pytest.raises(WiringError, match="has no output port 'z'"):
        d.record("s.g.z")


def test_flat_names_taken_twice_and_depth_beyond_the_cap_are_refused():
    d = Diagram()
    d.add("s", doubler())
    d.add("s.g", Gain(1.0))  # a scoped name written flat
    with pytest.raises(DiagramError, match="two blocks are called 's.g'"):
        flatten(d)
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("s", nested(MAX_DEPTH + 1))
    d.connect("c.y", "s.u")
    with pytest.raises(DiagramError, match=f"more than {MAX_DEPTH} subsystems deep"):
        flatten(d)


def test_members_inside_a_subsystem_count_for_the_diagram():
    from blocks.engine.members import Members

    inner = Diagram()
    inner.add("g", Gain(Members([1.0, 2.0, 3.0])))
    sub = Subsystem(inner, inputs={"u": "g.u"}, outputs={"y": "g.y"})
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("s", sub)
    d.connect("c.y", "s.u")
    d.record("s.y")
    assert d.members() == 3
    results = Simulator(d, base_step=1.0, engine="interpreted").run(1.0)
    np.testing.assert_array_equal(results["s.y"][:, 0, 0], [1.0, 2.0, 3.0])
