"""Execution order follows direct feedthrough; algebraic loops are refused by name."""

import pytest

from blocks import Diagram, Simulator
from blocks.engine.schedule import feedthrough_order
from blocks.errors import AlgebraicLoopError
from blocks.library import Constant, Gain, Sum, UnitDelay

from .helpers import Probe


def chain(*kinds: bool) -> Diagram:
    """c -> p0 -> p1 -> ..., added to the diagram in reverse order."""
    d = Diagram()
    names = [f"p{i}" for i in range(len(kinds))]
    for name, ft in reversed(list(zip(names, kinds, strict=True))):
        d.add(name, Probe(name, feedthrough=ft))
    d.add("c", Constant(1.0))
    prev = "c.y"
    for name in names:
        d.connect(prev, f"{name}.u")
        prev = f"{name}.y"
    return d


def test_feedthrough_blocks_run_after_their_drivers_whatever_the_insertion_order():
    order = feedthrough_order(chain(True, True, True))
    assert order.index("c") < order.index("p0") < order.index("p1") < order.index("p2")


def test_block_without_feedthrough_need_not_wait_for_its_driver():
    # p1 has no feedthrough: it may run before p0 (here it keeps its insertion place, first).
    order = feedthrough_order(chain(True, False, True))
    assert order.index("p1") < order.index("p0")
    assert order.index("p1") < order.index("p2")
    assert order.index("c") < order.index("p0")


def test_outputs_are_computed_in_plan_order_within_a_tick():
    d = chain(True, True, True)
    d.record("p2.y")
    Probe.log = []
    Simulator(d, base_step=1.0).run(0.0)
    assert Probe.log == ["p0", "p1", "p2"]


def test_feedthrough_chain_propagates_within_one_tick_and_delay_by_one():
    d = chain(True, False, True)
    d.record("p0.y", "p1.y", "p2.y")
    r = Simulator(d, base_step=1.0).run(2.0)
    assert r["p0.y"][:, 0].tolist() == [1.0, 1.0, 1.0]
    assert r["p1.y"][:, 0].tolist() == [0.0, 1.0, 1.0]  # one tick late: no feedthrough
    assert r["p2.y"][:, 0].tolist() == [0.0, 1.0, 1.0]


def loop_diagram() -> Diagram:
    d = Diagram()
    d.add("ref", Constant(1.0))
    d.add("err", Sum("+-"))
    d.add("ctrl", Gain(2.0))
    d.add("plant", Gain(0.5))
    d.connect("ref.y", "err.u1")
    d.connect("err.y", "ctrl.u")
    d.connect("ctrl.y", "plant.u")
    d.connect("plant.y", "err.u2")
    return d


def test_algebraic_loop_is_refused_with_the_cycle_spelled_port_by_port():
    with pytest.raises(AlgebraicLoopError) as info:
        Simulator(loop_diagram(), base_step=0.1)
    message = str(info.value)
    assert "algebraic loop through blocks" in message
    assert "err.u2 -> err.y -> ctrl.u -> ctrl.y -> plant.u -> plant.y -> err.u2" in message
    assert info.value.cycle == [
        "err.u2",
        "err.y",
        "ctrl.u",
        "ctrl.y",
        "plant.u",
        "plant.y",
    ]
    assert "unit delay" in message


def test_a_unit_delay_breaks_the_loop():
    d = Diagram()
    d.add("ref", Constant(1.0))
    d.add("err", Sum("+-"))
    d.add("ctrl", Gain(0.5))
    d.add("z", UnitDelay())
    d.connect("ref.y", "err.u1")
    d.connect("err.y", "ctrl.u")
    d.connect("ctrl.y", "z.u")
    d.connect("z.y", "err.u2")
    d.record("z.y")
    r = Simulator(d, base_step=1.0).run(3.0)
    # z[k+1] = 0.5 (1 - z[k]), z[0] = 0
    assert r["z.y"][:, 0].tolist() == [0.0, 0.5, 0.25, 0.375]


def test_a_loop_through_thousands_of_blocks_is_still_spelled_out():
    d = Diagram()
    n = 3000
    for i in range(n):
        d.add(f"g{i}", Gain(1.0))
    for i in range(n):
        d.connect(f"g{i}.y", f"g{(i + 1) % n}.u")
    with pytest.raises(AlgebraicLoopError) as info:
        Simulator(d, base_step=1.0)
    assert len(info.value.cycle) == 2 * n
    assert info.value.cycle[:2] == ["g0.u", "g0.y"]


def test_a_cycle_through_a_port_without_feedthrough_needs_the_block_split():
    import control

    from blocks.library import LTI

    # y1 = state, y2 = u (feedthrough): y1 -> gain -> u is no algebraic loop port by port,
    # but one call computes both outputs, so the blocks cannot be ordered.
    sys = control.ss([[-1.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]])
    d = Diagram()
    d.add("f", LTI(sys, dt=0.1, outputs={"y1": 1, "y2": 1}))
    d.add("g", Gain(0.5))
    d.connect("f.y1", "g.u")
    d.connect("g.y", "f.u")
    with pytest.raises(AlgebraicLoopError, match="split a block whose outputs differ"):
        Simulator(d)
