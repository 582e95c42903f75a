"""Multi-rate timing: integer ticks, hits every n ticks with offsets, held outputs."""

import numpy as np
import pytest

from blocks import Diagram, SampleTime, Simulator
from blocks.engine.block import base_step_of
from blocks.errors import SampleTimeError
from blocks.library import ZeroOrderHold

from .helpers import Clock, Counter


def test_slow_block_updates_exactly_every_n_ticks_with_its_offset():
    d = Diagram()
    d.add("fast", Counter())
    d.add("slow", Counter(dt=0.005, offset=0.002))
    d.record("fast.n", "slow.n")
    r = Simulator(d, base_step=0.001).run(0.02)
    fast = r["fast.n"][:, 0]
    slow = r["slow.n"][:, 0]
    assert fast.tolist() == list(range(21))
    # Hits at ticks 2, 7, 12, 17. At each hit the output shows the hits so far
    # (0, 1, 2, 3) and holds it until the next hit; the update counts the hit.
    expected = [0] * 7 + [1] * 5 + [2] * 5 + [3] * 4
    assert slow.tolist() == expected


def test_time_comes_from_integer_ticks_without_drift():
    d = Diagram()
    d.add("clock", Clock())
    d.record("clock.t")
    r = Simulator(d, base_step=0.001).run(10.0)
    assert len(r.t) == 10001
    t = r["clock.t"][:, 0]
    assert np.array_equal(t, np.arange(10001) * 0.001)
    assert t[-1] == 10.0


def test_slow_output_is_held_between_its_hits_and_zero_before_the_first():
    d = Diagram()
    d.add("clock", Clock())
    d.add("slow", Clock(dt=0.004, offset=0.001))
    d.record("slow.t")
    r = Simulator(d, base_step=0.001).run(0.01)
    assert r["slow.t"][:, 0].tolist() == pytest.approx(
        [0, 0.001, 0.001, 0.001, 0.001, 0.005, 0.005, 0.005, 0.005, 0.009, 0.009]
    )


def test_zero_order_hold_samples_a_fast_signal_at_its_own_rate():
    d = Diagram()
    d.add("clock", Clock())
    d.add("hold", ZeroOrderHold(dt=0.003))
    d.connect("clock.t", "hold.u")
    d.record("hold.y")
    r = Simulator(d, base_step=0.001).run(0.008)
    assert r["hold.y"][:, 0].tolist() == pytest.approx(
        [0, 0, 0, 0.003, 0.003, 0.003, 0.006, 0.006, 0.006]
    )


def test_recorder_at_a_slower_rate_logs_on_its_own_time_base():
    d = Diagram()
    d.add("clock", Clock())
    d.record("clock.t", period=0.005)
    r = Simulator(d, base_step=0.001).run(0.02)
    assert r.t.tolist() == pytest.approx([0, 0.005, 0.01, 0.015, 0.02])
    assert r["clock.t"][:, 0].tolist() == pytest.approx(r.t.tolist())


def test_base_step_defaults_to_the_largest_common_divisor_of_the_periods():
    assert base_step_of([0.001, 0.0025]) == pytest.approx(0.0005)
    assert base_step_of([0.01, 0.03]) == pytest.approx(0.01)
    d = Diagram()
    d.add("a", Counter(dt=0.002))
    d.add("b", Counter(dt=0.003))
    assert Simulator(d).base_step == pytest.approx(0.001)


def test_period_that_is_not_a_multiple_of_the_base_step_is_refused_by_name():
    d = Diagram()
    d.add("slow", Counter(dt=0.0015))
    with pytest.raises(SampleTimeError) as info:
        Simulator(d, base_step=0.001)
    assert "block 'slow'" in str(info.value)
    assert "0.0015 s is not a whole multiple of the base step 0.001 s" in str(info.value)
    assert info.value.block == "slow"


@pytest.mark.parametrize(
    ("period", "offset", "text"),
    [(0.0, 0.0, "must be positive"), (-1.0, 0.0, "must be positive"), (1.0, 1.0, "[0, period)")],
)
def test_bad_sample_times_are_refused(period, offset, text):
    with pytest.raises(SampleTimeError, match=text.replace("[", r"\[").replace(")", r"\)")):
        SampleTime(period, offset)


def test_base_step_must_be_positive():
    d = Diagram()
    d.add("a", Counter())
    with pytest.raises(SampleTimeError, match="base step must be positive"):
        Simulator(d, base_step=0.0)
    with pytest.raises(SampleTimeError, match="give the base step"):
        Simulator(d)
