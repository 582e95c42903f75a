"""The engine's own limits: located errors instead of overflows, and linear ordering."""

from __future__ import annotations

import gc
import math
import time

import pytest

from blocks import Diagram, SampleTime, Simulator
from blocks.engine.schedule import feedthrough_order
from blocks.errors import SampleTimeError, SimulationError
from blocks.library import Constant, Gain, UnitDelay


@pytest.mark.parametrize("period", [math.inf, math.nan])
def test_a_sample_time_must_be_finite(period):
    with pytest.raises(SampleTimeError, match="must be finite"):
        SampleTime(period)


def test_a_period_finer_than_the_engine_resolves_is_refused():
    d = Diagram()
    d.add("z", UnitDelay(dt=1e-300))
    d.add("c", Constant(1.0))
    d.connect("c.y", "z.u")
    with pytest.raises(SampleTimeError, match="block .z.: .* finer than the engine resolves"):
        Simulator(d)


def test_a_hyperperiod_too_long_names_the_block():
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("a", UnitDelay(dt=0.001 * 1009))
    d.add("b", UnitDelay(dt=0.001 * 1013))
    d.connect("c.y", "a.u")
    d.connect("c.y", "b.u")
    with pytest.raises(SampleTimeError, match="block 'b'.*hyperperiod") as info:
        Simulator(d, base_step=0.001)
    assert info.value.block == "b"


def test_a_duration_of_too_many_ticks_is_a_simulation_error():
    d = Diagram()
    d.add("c", Constant(1.0))
    d.record("c.y")
    with pytest.raises(SimulationError, match="ticks"):
        Simulator(d, base_step=0.1).run(1e308)


def test_a_wide_scalar_gain_keeps_one_coefficient():
    gain = Gain(3.0, width=100_000)
    assert gain.output(0.0, (), [(1.0,) * 100_000])[0][-1] == 3.0


def test_ordering_a_deep_chain_is_linear():
    def chain(n):
        d = Diagram()
        d.add("b0", Constant(1.0))
        for i in range(1, n):
            d.add(f"b{i}", Gain(1.0))
            d.connect(f"b{i - 1}.y", f"b{i}.u")
        return d

    def seconds(d):
        started = time.process_time()
        order = feedthrough_order(d)
        assert order == list(d.blocks)
        return time.process_time() - started

    small, large = chain(2000), chain(8000)
    gc.collect()
    gc.disable()  # its collections grow with the heap, not with the algorithm
    try:
        times = [min(seconds(d) for _ in range(3)) for d in (small, large)]
    finally:
        gc.enable()
    # 4x the blocks: linear is 4x, quadratic 16x; under load a larger working set costs
    # more CPU per step (shared caches), so the bound sits below quadratic, not near linear.
    assert times[1] < 12 * max(times[0], 1e-3), times
