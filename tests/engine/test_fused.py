"""The fused fast path gives the interpreted loop's results, bit for bit, and its errors."""

import math

import control
import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.engine.emit import linear_combination
from blocks.errors import BlockFailure, NonFiniteError
from blocks.library import (
    LTI,
    Constant,
    Demux,
    DiscreteCallable,
    FunctionBlock,
    Gain,
    Mux,
    Saturation,
    Sine,
    Step,
    Sum,
    UnitDelay,
)

from .helpers import growing


def rich_loop() -> Diagram:
    """A loop through every basic block that can be emitted, and two that are called."""
    d = Diagram("rich")
    d.add("ref", Sine(amplitude=0.7, frequency=0.3, phase=0.2, bias=0.1, width=2))
    d.add("kick", Step(step_time=0.25, initial=0.0, final=[0.5, -0.5], width=2))
    d.add("bias", Constant([0.05, -0.02]))
    d.add("inputs", Sum("++-", width=2))
    d.add("err", Sum("+-", width=2))
    d.add("ctrl", Gain([[3.0, 0.0], [0.5, 2.0]]))
    d.add("sat", Saturation(-1.5, [1.0, 2.0], width=2))
    d.add(
        "plant",
        LTI(
            control.tf(
                [[[1.0], [0.0]], [[0.2], [1.0, 1.0]]],
                [[[1.0, 0.8, 2.0], [1.0]], [[1.0, 3.0], [1.0, 0.5, 1.0]]],
            ),
            dt=0.01,
            outputs={"y": 2},
        ),
    )
    d.add("z", UnitDelay(width=2, initial=[0.1, 0.0]))
    d.add("split", Demux([1, 1]))
    d.add("join", Mux([1, 1]))
    d.add("square", FunctionBlock(lambda t, u: u[0] * u[0], inputs={"u": 1}))
    d.add(
        "acc",
        DiscreteCallable(
            output=lambda t, x, u: ((x[0],),),
            update=lambda t, x, u: (0.99 * x[0] + 0.01 * u[0][0],),
            initial_state=[0.0],
            inputs={"u": 1},
            outputs={"y": 1},
            feedthrough=False,
        ),
    )
    d.connect("ref.y", "inputs.u1")
    d.connect("kick.y", "inputs.u2")
    d.connect("bias.y", "inputs.u3")
    d.connect("inputs.y", "err.u1")
    d.connect("z.y", "err.u2")
    d.connect("err.y", "ctrl.u")
    d.connect("ctrl.y", "sat.u")
    d.connect("sat.y", "plant.u")
    d.connect("plant.y", "split.u")
    d.connect("split.y1", "join.u1")
    d.connect("split.y2", "square.u")
    d.connect("square.y", "join.u2")
    d.connect("join.y", "z.u")
    d.connect("split.y1", "acc.u")
    d.record("plant.y", "sat.y", "z.y", "acc.y", "square.y")
    return d


def test_fused_equals_interpreted_bit_for_bit():
    fused = Simulator(rich_loop(), base_step=0.01)
    plain = Simulator(rich_loop(), base_step=0.01, fused=False)
    assert fused.fused_source is not None and plain.fused_source is None
    a, b = fused.run(3.0), plain.run(3.0)
    for name in b.signals:
        assert np.array_equal(a[name], b[name]), name
    assert np.array_equal(a.t, b.t)


def test_emitted_and_called_blocks():
    sim = Simulator(rich_loop(), base_step=0.01)
    assert set(sim._fused.called_blocks) == {"square", "acc"}
    assert "plant" in sim._fused.emitted_blocks


def test_multi_rate_and_member_runs_take_the_interpreted_loop():
    from blocks import Members

    d = rich_loop()
    d.add("slow", UnitDelay(dt=0.02))
    d.add("one", Constant(1.0))
    d.connect("one.y", "slow.u")
    assert Simulator(d, base_step=0.01).fused_source is None
    d2 = Diagram()
    d2.add("g", Gain(Members([1.0, 2.0])))
    d2.add("c", Constant(1.0))
    d2.connect("c.y", "g.u")
    assert Simulator(d2, base_step=0.1).fused_source is None


def test_the_source_holds_only_our_names_and_numbers():
    source = Simulator(rich_loop(), base_step=0.01).fused_source
    assert "rich" not in source  # the diagram's name only labels the code object
    for word in ("import", "eval", "exec", "open(", "__"):
        assert word not in source


def test_non_finite_in_the_fused_path_is_reported_as_in_the_interpreted_loop():
    errors = []
    for fused in (True, False):
        with pytest.raises(NonFiniteError) as info:
            Simulator(growing(), base_step=0.01, fused=fused).run(100.0)
        errors.append(info.value)
    assert str(errors[0]) == str(errors[1])
    assert len(errors[0].results.t) == len(errors[1].results.t)
    assert np.array_equal(errors[0].results["z.y"], errors[1].results["z.y"])


def test_an_exception_in_the_fused_path_names_the_block():
    def boom(t, u):
        if t > 0.25:
            raise ValueError("bad input")
        return u[0]

    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("f", FunctionBlock(boom, inputs={"u": 1}))
    d.add("z", UnitDelay())
    d.connect("c.y", "f.u")
    d.connect("f.y", "z.u")
    d.record("z.y")
    with pytest.raises(BlockFailure) as info:
        Simulator(d, base_step=0.1).run(1.0)
    assert "block 'f' failed in output(): ValueError: bad input" in str(info.value)
    assert len(info.value.results.t) == 3


def test_linear_combination_is_exact_source():
    terms = [(1.0, "a"), (-1.0, "b"), (0.0, "c"), (2.5, "d")]
    assert linear_combination(terms) == "a - b + 2.5 * d"
    assert linear_combination([(-1.0, "a")]) == "-a"
    assert linear_combination([]) == "0.0"
    assert linear_combination([(0.0, "a")], keep_zeros=True) == "0.0 * a"
    # repr round-trips a float exactly, so the emitted constant is the coefficient itself
    assert linear_combination([(math.pi, "x")]) == f"{math.pi!r} * x"
    assert float(repr(math.pi)) == math.pi
