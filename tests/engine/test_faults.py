"""A run that diverges stops at the first non-finite value; a failing block is named."""

import math

import numpy as np
import pytest

from blocks import Diagram, Members, Simulator
from blocks.errors import BlockFailure, NonFiniteError
from blocks.library import Constant, FunctionBlock

from .helpers import growing


def test_non_finite_output_stops_the_run_naming_time_block_and_port():
    with pytest.raises(NonFiniteError) as info:
        Simulator(growing(), base_step=0.01).run(100.0)
    err = info.value
    # z overflows first in the output of g (g.y = 10 z); z's state follows in the same tick.
    assert err.block == "g"
    assert err.port == "y"
    k = round(err.time / 0.01)
    assert 300 < k < 320
    assert f"t = {err.time:.6g} s (tick {k}): block 'g' output y[0] = inf is not finite" in str(err)
    results = err.results
    assert results.status == "failed"
    assert len(results.t) == k + 1  # every tick up to the faulty one is kept
    assert np.all(np.isfinite(results["z.y"][:-1]))
    assert results.metadata["error"] == str(err)


def test_nan_from_a_function_block_is_reported_there():
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("f", FunctionBlock(lambda t, u: math.nan if t >= 0.05 else u[0], inputs={"u": 1}))
    d.connect("c.y", "f.u")
    d.record("f.y")
    with pytest.raises(NonFiniteError) as info:
        Simulator(d, base_step=0.01).run(1.0)
    assert info.value.block == "f"
    assert info.value.time == pytest.approx(0.05)
    assert "y[0] = nan" in str(info.value)


def test_non_finite_member_is_named():
    with pytest.raises(NonFiniteError) as info:
        Simulator(growing(Members([0.5, 10.0])), base_step=0.01).run(100.0)
    assert "of member 1" in str(info.value)


def test_an_exception_in_a_block_names_block_stage_and_time():
    def fails_late(t, u):
        if t > 0.35:
            raise ZeroDivisionError("division by zero")
        return u[0]

    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("f", FunctionBlock(fails_late, inputs={"u": 1}))
    d.connect("c.y", "f.u")
    d.record("f.y")
    with pytest.raises(BlockFailure) as info:
        Simulator(d, base_step=0.1).run(1.0)
    message = str(info.value)
    assert "block 'f' failed in output(): ZeroDivisionError: division by zero" in message
    assert info.value.time == pytest.approx(0.4)
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    assert len(info.value.results.t) == 4


def test_keyboard_interrupt_returns_results_so_far():
    def interrupt(t, u):
        if t >= 0.5:
            raise KeyboardInterrupt
        return u[0]

    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("f", FunctionBlock(interrupt, inputs={"u": 1}))
    d.connect("c.y", "f.u")
    d.record("c.y")
    r = Simulator(d, base_step=0.1).run(1.0)
    assert r.status == "interrupted"
    assert len(r.t) == 5
