"""A block that cannot be rewound (an FMU, anything with outside state) is called once per tick.

When another block fails, the engines name that block from what the tick computed; they
never call the outside-state block again to reproduce the failure (issue 10: the fused loop
replayed the tick and called the FMU a second time).
"""

from __future__ import annotations

import math

import pytest

from blocks import Block, Diagram, Simulator
from blocks.errors import BlockFailure, NonFiniteError, StopRequested
from blocks.library import Constant, Gain, Sum, UnitDelay
from blocks.library.arm.two_link_arm import TwoLinkArm


class OutsideCounter(Block):
    """y = the number of updates so far, kept outside the run state (as an FMU keeps its own)."""

    rewindable = False
    traceable = False

    def __init__(self) -> None:
        self.calls: list[tuple[str, float]] = []
        self.steps = 0
        super().__init__(outputs={"y": 1}, feedthrough=False, sample_time=0.1)

    def initial_state(self) -> tuple:
        return (0.0,)

    def output(self, t, state, inputs):
        self.calls.append(("output", t))
        return ((float(self.steps),),)

    def update(self, t, state, inputs):
        self.calls.append(("update", t))
        self.steps += 1
        return (state[0] + 1.0,)


def _assert_once_per_tick(counter: OutsideCounter) -> None:
    seen = set()
    for call in counter.calls:
        assert call not in seen, f"{call} was called twice"
        seen.add(call)


@pytest.mark.parametrize("engine", ["python", "interpreted", "auto"])
def test_a_non_finite_value_elsewhere_does_not_call_the_outside_block_again(engine):
    counter = OutsideCounter()
    d = Diagram()
    d.add("fmu", counter)
    d.add("grow", Gain(1e200))
    d.add("loop", Sum("++"))
    d.add("z", UnitDelay(initial=1.0, dt=0.1))
    d.connect("fmu.y", "loop.u1")
    d.connect("z.y", "grow.u")
    d.connect("grow.y", "loop.u2")
    d.connect("loop.y", "z.u")
    d.record("fmu.y", "z.y")
    with pytest.raises(NonFiniteError) as info:
        Simulator(d, engine=engine).run(10.0)
    _assert_once_per_tick(counter)
    assert info.value.block == "grow"
    rows = info.value.results["fmu.y"][:, 0]
    assert rows.tolist() == [float(i) for i in range(len(rows))]  # the last row is right too


@pytest.mark.parametrize("engine", ["python", "interpreted"])
def test_an_exception_elsewhere_does_not_call_the_outside_block_again(engine):
    class FailsLate(Block):
        def __init__(self):
            super().__init__(inputs={"u": 1}, outputs={"y": 1})

        def output(self, t, state, inputs):
            return ((math.sqrt(2.5 - inputs[0][0]),),)  # math.sqrt(-0.5) raises at step 3

    counter = OutsideCounter()
    d = Diagram()
    d.add("fmu", counter)
    d.add("late", FailsLate())
    d.connect("fmu.y", "late.u")
    d.record("late.y")
    with pytest.raises(BlockFailure, match="block 'late' failed in output"):
        Simulator(d, engine=engine).run(10.0)
    _assert_once_per_tick(counter)
    assert counter.steps == 3


def test_a_guard_of_a_traced_block_is_explained_without_calling_the_outside_block():
    counter = OutsideCounter()
    d = Diagram()
    d.add("fmu", counter)
    d.add("arm", TwoLinkArm(wall=False, dt=0.1))
    d.add("push", Constant([60.0, 0.0]))
    d.connect("push.y", "arm.Fa")
    d.record("arm.x", "fmu.y")
    with pytest.raises(BlockFailure, match="block 'arm' failed in update.*singular"):
        Simulator(d, engine="python").run(50.0)
    _assert_once_per_tick(counter)


@pytest.mark.parametrize("engine", ["python", "interpreted"])
def test_a_stop_request_keeps_the_rows_of_its_tick(engine):
    class StopsAtThree(OutsideCounter):
        def update(self, t, state, inputs):
            if self.steps == 3:
                raise StopRequested("the FMU asked to end the simulation")
            return super().update(t, state, inputs)

    d = Diagram()
    d.add("fmu", StopsAtThree())
    d.add("g", Gain(2.0))
    d.connect("fmu.y", "g.u")
    d.record("g.y")
    results = Simulator(d, engine=engine).run(10.0)
    assert results.status == "stopped"
    assert results["g.y"][:, 0].tolist() == [0.0, 2.0, 4.0, 6.0]
    assert results.metadata["stopped_by"] == "fmu"
    assert results.metadata["stop_time"] == pytest.approx(0.3)
