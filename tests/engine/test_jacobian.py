"""Forward-mode derivatives of traced programs, against independent math.

Random expressions are built once as Python closures and run twice: on floats
(the independent reference: its values, and central differences of it) and on
traced leaves (the program :func:`differentiate` works on). Hand-derived
gradients check each rule on its own, and a nonlinear block's traced
right-hand side is checked against its hand Jacobian and finite differences.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from blocks import Block, Diagram, Simulator
from blocks.engine import ops
from blocks.engine.continuous.interpreted import InterpretedFunctions
from blocks.engine.trace.continuous_trace import trace_continuous
from blocks.engine.trace.ir import Node, Program
from blocks.engine.trace.jacobian import (
    NoDerivativeRule,
    NotDifferentiable,
    Seeds,
    differentiate,
)
from blocks.engine.trace.tracer import Recording, Traced
from blocks.library import Constant, Gain, Sum

N_STATES = 3


def traced(fn, x, held=(), args=()):
    """Trace ``fn(xs, hs, us)`` on leaves and differentiate it at x (all columns seeded)."""
    rec = Recording()
    xs = [rec.leaf("state", i) for i in range(len(x))]
    hs = [rec.leaf("held", j) for j in range(len(held))]
    us = [rec.leaf("arg", k) for k in range(len(args))]
    out = fn(xs, hs, us)
    node = out.index if isinstance(out, Traced) else rec.constant(out)
    if isinstance(out, Traced) and out.dtype == "b":
        node = rec.add("b2f", (node,), None, "f")
    seeds = Seeds(
        states=tuple(range(len(x))), held=tuple(range(len(held))), args=tuple(range(len(args)))
    )
    ev = differentiate(
        rec.program, [node], seeds, t=0.0, states=list(x), held=list(held), args=list(args)
    )
    return ev.value(node), ev.row(node)


def central(fn, x, h=1e-6):
    """Central differences of ``fn`` (a function of a flat vector of floats)."""
    x = np.asarray(x, dtype=float)
    grad = np.zeros(x.size)
    for i in range(x.size):
        plus, minus = x.copy(), x.copy()
        plus[i] += h
        minus[i] -= h
        grad[i] = (fn(plus.tolist()) - fn(minus.tolist())) / (plus[i] - minus[i])
    return grad


# -- random programs --------------------------------------------------------------------------


def random_expression(rng: random.Random, depth: int):
    """A random smooth-almost-everywhere expression of the leaves, as a closure."""
    if depth == 0:
        pick = rng.random()
        if pick < 0.6:
            i = rng.randrange(N_STATES)
            return lambda xs, hs, us: xs[i]
        if pick < 0.8:
            return lambda xs, hs, us: hs[0]
        c = rng.uniform(-2.0, 2.0)
        return lambda xs, hs, us: c
    a = random_expression(rng, depth - 1)
    b = random_expression(rng, depth - 1)
    unary = [
        lambda v: ops.sin(v),
        lambda v: ops.cos(v),
        lambda v: ops.tanh(v),
        lambda v: ops.atan(v),
        lambda v: ops.exp(ops.tanh(v)),
        lambda v: ops.log(1.0 + v * v),
        lambda v: ops.sqrt(2.0 + ops.sin(v)),
        lambda v: ops.fabs(v),
        lambda v: -v,
        lambda v: ops.sinh(ops.tanh(v)),
        lambda v: ops.cosh(ops.tanh(v)),
        lambda v: ops.asin(0.5 * ops.tanh(v)),
        lambda v: ops.acos(0.5 * ops.tanh(v)),
        lambda v: ops.tan(0.5 * ops.tanh(v)),
        lambda v: ops.log10(3.0 + ops.cos(v)),
        lambda v: ops.floor(v) + v,
        lambda v: ops.ceil(v) * 0.5 + v,
        lambda v: v % 0.7,
        lambda v: (1.5 + ops.sin(v)) ** 2.5,
        lambda v: v**3,
    ]
    binary = [
        lambda p, q: p + q,
        lambda p, q: p - q,
        lambda p, q: p * q,
        lambda p, q: p / (1.5 + ops.sin(q)),
        lambda p, q: (1.2 + ops.tanh(p)) ** q,
        lambda p, q: ops.atan2(p, 1.0 + q * q),
        lambda p, q: ops.hypot(p, q),
        lambda p, q: ops.where(p > q, p * q, p - q),
        lambda p, q: ops.minimum(p, q) + ops.maximum(p, 0.3 * q),
        lambda p, q: p % (2.0 + ops.cos(q)),
        lambda p, q: p // 0.9 + q,
        lambda p, q: ops.where((p > 0.0) & ~(q > 1.0), p, q) * ops.where(p < q, 1.0, 2.0),
    ]
    if rng.random() < 0.4:
        f = rng.choice(unary)
        return lambda xs, hs, us: f(a(xs, hs, us))
    g = rng.choice(binary)
    return lambda xs, hs, us: g(a(xs, hs, us), b(xs, hs, us))


@pytest.mark.parametrize("seed", range(60))
def test_random_programs_match_floats_and_their_central_differences(seed):
    rng = random.Random(seed)
    fn = random_expression(rng, depth=4)
    x = [rng.uniform(-1.5, 1.5) for _ in range(N_STATES)]
    held = [rng.uniform(-1.0, 1.0)]
    value, row = traced(fn, x, held)
    on_floats = fn(x, held, [])
    assert value == on_floats  # the Python engine's float semantics, bit for bit
    fd = central(lambda v: float(fn(v[:N_STATES], v[N_STATES:], [])), x + held)
    np.testing.assert_allclose(row, fd, rtol=1e-6, atol=1e-7)


# -- hand derivatives -------------------------------------------------------------------------


def test_a_smooth_function_has_its_hand_gradient():
    # f = sin(x) e^y / (1 + x²) + x^y
    def f(xs, hs, us):
        x, y = xs
        return ops.sin(x) * ops.exp(y) / (1.0 + x * x) + x**y

    x, y = 0.7, -0.4
    value, row = traced(f, [x, y])
    q = 1.0 + x * x
    dfdx = (math.cos(x) * q - math.sin(x) * 2 * x) * math.exp(y) / q**2 + y * x ** (y - 1)
    dfdy = math.sin(x) * math.exp(y) / q + x**y * math.log(x)
    assert value == pytest.approx(math.sin(x) * math.exp(y) / q + x**y, rel=1e-15)
    np.testing.assert_allclose(row, [dfdx, dfdy], rtol=1e-14)


def test_trigonometric_and_two_argument_rules():
    x, y = 0.3, -1.2
    _, row = traced(lambda xs, hs, us: ops.atan2(xs[0], xs[1]), [x, y])
    np.testing.assert_allclose(row, [y / (x * x + y * y), -x / (x * x + y * y)], rtol=1e-14)
    _, row = traced(lambda xs, hs, us: ops.hypot(xs[0], xs[1]), [x, y])
    np.testing.assert_allclose(row, [x / math.hypot(x, y), y / math.hypot(x, y)], rtol=1e-14)
    _, row = traced(lambda xs, hs, us: ops.tan(xs[0]) + ops.asin(xs[0]), [x])
    np.testing.assert_allclose(row, [1 / math.cos(x) ** 2 + 1 / math.sqrt(1 - x * x)], rtol=1e-14)
    _, row = traced(lambda xs, hs, us: ops.log10(xs[0]) + ops.acos(xs[0]), [x])
    np.testing.assert_allclose(row, [1 / (x * math.log(10)) - 1 / math.sqrt(1 - x * x)], rtol=1e-14)


def test_select_takes_the_derivative_of_the_branch_taken():
    def f(xs, hs, us):
        return ops.where(xs[0] > 0.0, xs[0] * xs[0], -3.0 * xs[0])

    assert traced(f, [2.0])[1].tolist() == [4.0]
    assert traced(f, [-2.0])[1].tolist() == [-3.0]
    # a condition as a number (b2f) and a comparison have no derivative
    assert traced(lambda xs, hs, us: (xs[0] > 1.0) * 1.0 + 0.0 * xs[0], [2.0])[1].tolist() == [0.0]


def test_steps_are_flat_and_mod_is_slope_one_in_its_first_argument():
    a, b = 5.3, 1.5  # a mod b = a - 3 b, so d/da = 1 and d/db = -3
    value, row = traced(lambda xs, hs, us: xs[0] % xs[1], [a, b])
    assert value == a % b
    np.testing.assert_allclose(row, [1.0, -3.0], rtol=1e-15)
    value, row = traced(lambda xs, hs, us: -a % xs[0], [b])  # -5.3 mod 1.5 = -5.3 + 4·1.5
    np.testing.assert_allclose(row, [4.0], rtol=1e-15)
    for step in (ops.floor, ops.ceil):
        assert traced(lambda xs, hs, us, step=step: step(xs[0]), [a])[1].tolist() == [0.0]
    assert traced(lambda xs, hs, us: xs[0] // xs[1], [a, b])[1].tolist() == [0.0, 0.0]
    assert traced(lambda xs, hs, us: ops.fabs(xs[0]), [-a])[1].tolist() == [-1.0]


def test_pow_in_base_and_exponent():
    _, row = traced(lambda xs, hs, us: xs[0] ** 3.0, [-2.0])  # a negative base, fixed exponent
    assert row.tolist() == [12.0]
    _, row = traced(lambda xs, hs, us: 2.0 ** xs[0], [1.5])
    np.testing.assert_allclose(row, [2.0**1.5 * math.log(2.0)], rtol=1e-15)
    _, row = traced(lambda xs, hs, us: 0.0 ** xs[0], [1.5])  # 0^b = 0 for b > 0
    assert row.tolist() == [0.0]


def test_held_values_and_args_are_columns_after_the_states():
    def f(xs, hs, us):
        return xs[0] * hs[0] + 4.0 * us[0] * us[0] + hs[1]

    _, row = traced(f, [2.0], held=[3.0, 7.0], args=[0.5])
    assert row.tolist() == [3.0, 2.0, 1.0, 4.0]


def test_only_chosen_leaves_are_seeded_and_unneeded_nodes_are_not_evaluated():
    rec = Recording()
    x, y = rec.leaf("state", 0), rec.leaf("state", 5)
    out = x * y
    dead = rec.leaf("held", 0) / rec.leaf("held", 1)  # would divide by zero: never needed
    ev = differentiate(
        rec.program, [out.index], Seeds(states=(5,)), t=0.0, states=[2.0] + [0.0] * 4 + [3.0],
        held=[1.0, 0.0],
    )  # fmt: skip
    assert ev.row(out.index).tolist() == [2.0]
    assert ev.values[dead.index] is None


# -- what has no rule -------------------------------------------------------------------------


def test_an_op_without_a_rule_is_named():
    program = Program(
        nodes=[Node("state", (), 0, "f"), Node("opaque", (0,), (1, "output", 0), "f")],
        block_of=[-1, 1],
        stage_of=["output", "output"],
    )
    with pytest.raises(NoDerivativeRule, match=r"the op 'opaque'.*block 'ctrl' in output\(\)"):
        differentiate(
            program, [1], Seeds(states=(0,)), t=0.0, states=[1.0], held=[],
            block_names=["plant", "ctrl"],
        )  # fmt: skip
    program = Program(nodes=[Node("state", (), 0, "f"), Node("call", (0,), "erf", "f")])
    with pytest.raises(NoDerivativeRule, match="ops function 'erf'"):
        differentiate(program, [1], Seeds(states=(0,)), t=0.0, states=[1.0], held=[])


@pytest.mark.parametrize(
    ("fn", "x", "message"),
    [
        (lambda xs, hs, us: ops.sqrt(xs[0]), 0.0, "sqrt has no derivative at 0.0"),
        (lambda xs, hs, us: ops.log(xs[0]), 0.0, "log"),
        (lambda xs, hs, us: (-2.0) ** xs[0], 2.0, "negative base|varying exponent"),
        (lambda xs, hs, us: ops.asin(xs[0]), 1.0, "asin"),
    ],
)
def test_a_point_where_a_rule_is_undefined_is_refused(fn, x, message):
    with pytest.raises(NotDifferentiable, match=message):
        traced(fn, [x])


# -- a nonlinear block's traced right-hand side ---------------------------------------------


class Pendulum(Block):
    """θ̈ = −(g/l) sin θ − c θ̇ + u/(m l²): a damped pendulum with a torque input; y = θ."""

    def __init__(self, g=9.81, length=0.8, m=1.3, c=0.4, theta0=0.9):
        self.g, self.length, self.m, self.c, self.theta0 = g, length, m, c, theta0
        super().__init__(inputs={"u": 1}, outputs={"y": 1}, feedthrough=False, continuous_states=2)

    def initial_state(self):
        return (self.theta0, 0.0)

    def output(self, t, state, inputs):
        return ((state[0],),)

    def derivatives(self, t, state, inputs):
        theta, omega = state
        torque = inputs[0][0]
        inertia = self.m * self.length * self.length
        return (omega, -self.g / self.length * ops.sin(theta) - self.c * omega + torque / inertia)


def pendulum_loop(k=2.5):
    d = Diagram("pendulum")
    d.add("r", Constant(0.2))
    d.add("e", Sum("+-"))
    d.add("k", Gain(k))
    d.add("p", Pendulum())
    d.connect("r.y", "e.u1")
    d.connect("p.y", "e.u2")
    d.connect("e.y", "k.u")
    d.connect("k.y", "p.u")
    return d


def test_a_pendulum_loop_rhs_has_its_hand_jacobian_and_matches_central_differences():
    sim = Simulator(pendulum_loop(), base_step=0.01, engine="interpreted")
    part = sim.continuous
    rhs = trace_continuous(sim.plan, part).rhs
    outputs = [n for _, n in sorted(rhs.state_writes)]
    state = sim.initial_state()
    sim.advance(state, 37)
    flat = [c for s in state.states for c in s]
    held = [c for v in state.values for c in v]
    ev = differentiate(
        rhs.program, outputs, Seeds(states=part.y_index), t=0.37, states=flat, held=held
    )
    A = ev.jacobian(outputs)
    p = sim.diagram.blocks["p"]
    theta = state.states[sim.plan.slots["p"].index][0]
    stiffness = p.g / p.length * math.cos(theta) + 2.5 / (p.m * p.length * p.length)
    hand = [[0.0, 1.0], [-stiffness, -p.c]]
    np.testing.assert_allclose(A, hand, rtol=1e-14, atol=1e-15)

    functions = InterpretedFunctions(sim.plan, part, None)
    y0 = functions.gather(state.states)
    out = np.empty(2)
    functions.rhs(0.37, y0, (state.states, state.values), out)
    assert [ev.value(n) for n in outputs] == out.tolist()  # the same values as the solver's

    def f(y):
        result = np.empty(2)
        functions.rhs(0.37, np.asarray(y), (state.states, state.values), result)
        return result

    fd = np.column_stack([central(lambda y, i=i: f(y)[i], y0) for i in range(2)]).T
    np.testing.assert_allclose(A, fd, rtol=1e-7, atol=1e-8)
