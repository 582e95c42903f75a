"""A small harness per basic block: its output and update against the formula in its docstring."""

import control
import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.errors import ParameterError
from blocks.library import (
    LTI,
    Constant,
    Demux,
    DiscreteCallable,
    FunctionBlock,
    Gain,
    Mux,
    Saturation,
    Sum,
    UnitDelay,
)


def out(block, *inputs, state=None):
    return block.output(0.0, block.initial_state() if state is None else state, list(inputs))


def test_gain_scalar_and_matrix():
    assert out(Gain(2.0, width=3), (1.0, 2.0, 3.0)) == ((2.0, 4.0, 6.0),)
    assert out(Gain([[1.0, 2.0], [0.0, -1.0], [3.0, 0.0]]), (1.0, 1.0)) == ((3.0, -1.0, 3.0),)
    with pytest.raises(ParameterError):
        Gain([1.0, 2.0])


def test_sum_with_signs():
    assert out(Sum("+-", width=2), (5.0, 1.0), (2.0, 3.0)) == ((3.0, -2.0),)
    assert out(Sum("++", width=1), (5.0,), (2.0,)) == ((7.0,),)
    assert out(Sum("-+-"), (1.0,), (10.0,), (100.0,)) == ((-91.0,),)
    with pytest.raises(ParameterError, match="string of \\+ and -"):
        Sum("+*")


def test_mux_demux():
    assert out(Mux([2, 1]), (1.0, 2.0), (3.0,)) == ((1.0, 2.0, 3.0),)
    assert out(Demux([1, 2]), (1.0, 2.0, 3.0)) == ((1.0,), (2.0, 3.0))
    with pytest.raises(ParameterError):
        Mux([])


def test_saturation_scalar_and_per_component():
    assert out(Saturation(-1.0, 1.0, width=3), (-3.0, 0.5, 2.0)) == ((-1.0, 0.5, 1.0),)
    assert out(Saturation([0.0, -2.0], [1.0, 2.0], width=2), (-3.0, 3.0)) == ((0.0, 2.0),)
    members = out(Saturation(-1.0, 1.0), (np.array([-2.0, 0.0, 2.0]),))
    assert members[0][0].tolist() == [-1.0, 0.0, 1.0]
    with pytest.raises(ParameterError):
        Saturation(1.0, -1.0)


def test_unit_delay_state_and_output():
    d = UnitDelay(width=2, initial=[1.0, 2.0])
    update = d.update
    assert out(d, (9.0, 9.0)) == ((1.0, 2.0),)
    assert update(0.0, d.initial_state(), [(9.0, 8.0)]) == (9.0, 8.0)
    assert not d.has_direct_feedthrough


def test_constant():
    assert out(Constant([1.0, 2.0])) == ((1.0, 2.0),)
    assert Constant(3.0).output_ports[0].width == 1


def test_function_block_forms():
    f = FunctionBlock(lambda t, a, b: a[0] * b[0], inputs={"a": 1, "b": 1})
    assert out(f, (2.0,), (3.0,)) == ((6.0,),)
    g = FunctionBlock(
        lambda t, u: ((u[0], u[1]), (u[0] + u[1],)),
        inputs={"u": 2},
        outputs={"pair": 2, "total": 1},
    )
    assert out(g, (1.0, 2.0)) == ((1.0, 2.0), (3.0,))


def test_discrete_callable_protocol():
    acc = DiscreteCallable(
        output=lambda t, x, u: ((x[0],),),
        update=lambda t, x, u: (x[0] + u[0][0],),
        initial_state=[1.0],
        inputs={"u": 1},
        outputs={"y": 1},
        feedthrough=False,
        dt=0.1,
    )
    d = Diagram()
    d.add("c", Constant(2.0))
    d.add("acc", acc)
    d.connect("c.y", "acc.u")
    d.record("acc.y")
    r = Simulator(d).run(0.3)
    assert r["acc.y"][:, 0].tolist() == [1.0, 3.0, 5.0, 7.0]


def test_lti_methods_are_its_sampled_matrices():
    block = LTI(control.tf([1.0, 3.0], [1.0, 2.0, 5.0]), dt=0.05)
    A, B, C, D = block.discrete_matrices
    x, u = np.array([0.3, -0.2]), np.array([1.5])
    y = block.output(0.0, tuple(x), [tuple(u)])[0]
    np.testing.assert_allclose(y, C @ x + D @ u, rtol=1e-14)
    np.testing.assert_allclose(block.update(0.0, tuple(x), [tuple(u)]), A @ x + B @ u, rtol=1e-14)
