"""Linearizing one block or a group: against finite differences, python-control and closed forms."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks.analysis.block_linearization import linearize_blocks, trim_blocks
from blocks.analysis.errors import LinearizationError, TrimError
from blocks.engine import Diagram, Simulator
from blocks.library import LTI, Constant, Gain, Sum
from blocks.library.arm.two_link_arm import TwoLinkArm
from blocks.library.callable_block import FunctionBlock
from blocks.library.pid import PID
from blocks.library.sine import Sine

#: Central-difference step: eps^(1/3), the balance of truncation against round-off.
H = float(np.finfo(float).eps) ** (1 / 3)


def central_differences(f, x0: np.ndarray) -> np.ndarray:
    """d f / d x at x0, column by column (h = eps^(1/3) max(1, |x_i|))."""
    f0 = np.asarray(f(x0), dtype=float)
    J = np.zeros((f0.size, x0.size))
    for i in range(x0.size):
        h = H * max(1.0, abs(x0[i]))
        plus, minus = x0.copy(), x0.copy()
        plus[i] += h
        minus[i] -= h
        J[:, i] = (np.asarray(f(plus)) - np.asarray(f(minus))) / (plus[i] - minus[i])
    return J


def block_jacobians(block, t: float, x0, u0, stage: str = "update"):
    """(A, B, C, D) of a single block by central differences of its float functions."""
    n, widths = len(x0), [p.width for p in block.input_ports]

    def ports(u):
        out, k = [], 0
        for w in widths:
            out.append(tuple(float(v) for v in u[k : k + w]))
            k += w
        return tuple(out)

    def f(z):
        x, u = tuple(float(v) for v in z[:n]), ports(z[n:])
        return getattr(block, stage)(t, x, u)[: block.continuous_states or None]

    def g(z):
        x, u = tuple(float(v) for v in z[:n]), ports(z[n:])
        return [c for port in block.output(t, x, u) for c in port]

    z0 = np.concatenate([x0, u0]).astype(float)
    Jf, Jg = central_differences(f, z0), central_differences(g, z0)
    return Jf[:, :n], Jf[:, n:], Jg[:, :n], Jg[:, n:]


def assert_same_response(mine, theirs, points, rtol: float) -> None:
    """Two SISO systems (callables of z or s) agree at ``points``."""
    points = np.asarray(points)
    got = [complex(mine(p)) for p in points]
    np.testing.assert_allclose(got, [complex(theirs(p)) for p in points], rtol=rtol)


def wired(block, name: str = "b", source=None) -> Diagram:
    """``block`` with every input driven by its own constant (or ``source``), nothing else."""
    d = Diagram("wired")
    d.add(name, block)
    for port in block.input_ports:
        d.add(f"src_{port.name}", source or Constant([0.0] * port.width))
        d.connect(f"src_{port.name}.y", f"{name}.{port.name}")
    return d


# -- the PID ---------------------------------------------------------------------------------

PID_GAINS = {"Kp": 2.0, "Ki": 1.5, "Kd": 0.3, "Tf": 0.05}
METHODS = {"forward_euler": 0.0, "backward_euler": 1.0, "trapezoidal": 0.5}


def pid_transfer(T: float, c: float, Kp: float, Ki: float, Kd: float, Tf: float):
    """The PID's transfer e -> u within its limits, from its docstring's difference equations:
    I = Ki T (1 + c (z - 1))/(z - 1) e,  D = Kd (z - 1)/((Tf + c T)(z - 1) + T) e."""
    z = control.tf([1.0, 0.0], [1.0], T)
    return Kp + Ki * T * (1 + c * (z - 1)) / (z - 1) + Kd * (z - 1) / ((Tf + c * T) * (z - 1) + T)


@pytest.mark.parametrize("method", METHODS)
def test_a_discrete_pid_within_its_limits_is_its_transfer_function(method):
    T = 0.01
    pid = PID(**PID_GAINS, dt=T, method=method, lower=-10.0, upper=10.0)
    lin = linearize_blocks(wired(pid, "pid", Sine(amplitude=0.5, frequency=1.0)), "pid", at=0.37)
    assert lin.selection.kind == "discrete" and lin.system.dt == pytest.approx(T)
    expected = pid_transfer(T, METHODS[method], **PID_GAINS)
    points = np.exp(1j * np.array([0.3, 3.0, 30.0, 200.0]) * T)
    assert_same_response(lin.system, expected, points, rtol=1e-12)
    np.testing.assert_allclose(
        np.sort_complex(lin.poles()), np.sort_complex(control.poles(expected)), atol=1e-12
    )


def test_the_pid_jacobians_equal_central_differences_and_clamp_at_its_limit():
    T = 0.01
    pid = PID(**PID_GAINS, dt=T, lower=-1.0, upper=1.0)
    d = wired(pid, "pid")
    x0, u0 = np.array([0.4, -0.2]), np.array([0.2])
    lin = linearize_blocks(d, "pid", states={"pid.state": x0}, inputs={"pid.e": u0})
    for exact, approx in zip(
        (lin.A, lin.B, lin.C, lin.D), block_jacobians(pid, 0.0, x0, u0), strict=True
    ):
        np.testing.assert_allclose(exact, approx, rtol=1e-7, atol=1e-9)
    # Saturated (v = 0.8 + 2 e + ... > 1) with e > 0: the output is the limit, the integral holds.
    held = linearize_blocks(d, "pid", states={"pid.state": [0.9, 0.0]}, inputs={"pid.e": 0.5})
    assert held.y0[0] == 1.0
    np.testing.assert_array_equal(held.C, [[0.0, 0.0]])
    np.testing.assert_array_equal(held.D, [[0.0]])
    assert held.B[0, 0] == 0.0 and held.A[0, 0] == 1.0  # clamping: xi[k+1] = xi[k]


# -- the nonlinear arm -----------------------------------------------------------------------


def test_the_sampled_arm_jacobians_equal_central_differences():
    arm = TwoLinkArm(X0=(0.55, 0.1), qd0=(0.3, -0.2), dt=0.001)
    x0 = np.array([*arm.initial_state()])
    u0 = np.array([3.0, 12.0])
    lin = linearize_blocks(wired(arm, "arm"), "arm", inputs={"arm.Fa": u0})
    assert lin.selection.state_names == tuple(f"arm.state[{i}]" for i in range(4))
    expected = block_jacobians(arm, 0.0, x0, u0)
    for exact, approx in zip((lin.A, lin.B, lin.C, lin.D), expected, strict=True):
        np.testing.assert_allclose(exact, approx, rtol=1e-6, atol=1e-9)
    assert np.abs(lin.B).max() > 1e-6  # the actuator force moves the arm within a tick


def test_the_continuous_arm_in_contact_against_central_differences():
    # In contact (x1 > x1e): the wall's stiffness and damping enter A; the mode is held.
    arm = TwoLinkArm(X0=(0.66, 0.05), qd0=(0.1, 0.2), dt=0.0)
    assert arm.initial_state()[4] == 1.0
    x0 = np.array([*arm.initial_state()])
    u0 = np.array([-2.0, 5.0])
    lin = linearize_blocks(wired(arm, "arm"), "arm", inputs={"arm.Fa": u0}, base_step=0.001)
    assert lin.selection.kind == "continuous" and lin.system.dt == 0
    assert len(lin.selection.states) == 4  # the contact flag is held, not a state
    A, B, C, D = block_jacobians(arm, 0.0, x0, u0, stage="derivatives")
    np.testing.assert_allclose(lin.A, A[:, :4], rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(lin.B, B, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(lin.C, C[:, :4], rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(lin.D, D, atol=1e-12)


# -- LTI blocks and groups against python-control ----------------------------------------------


def test_an_lti_block_linearizes_to_the_system_it_simulates():
    plant = control.tf([2.0, 1.0], [1.0, 0.8, 4.0])
    sampled = LTI(plant, dt=0.02, method="tustin")
    lin = linearize_blocks(wired(sampled, "p"), "p", at=0.1)
    sim = sampled.discrete_system
    mine_all, theirs_all = (lin.A, lin.B, lin.C, lin.D), (sim.A, sim.B, sim.C, sim.D)
    for mine, theirs in zip(mine_all, theirs_all, strict=True):
        np.testing.assert_allclose(mine, theirs, rtol=1e-13, atol=1e-15)
    continuous = LTI(plant, method="continuous")
    lin = linearize_blocks(wired(continuous, "p"), "p", base_step=0.01)
    assert lin.selection.kind == "continuous"
    w = np.array([0.1, 2.0, 50.0])
    assert_same_response(lin.system, plant, 1j * w, rtol=1e-12)


def loop_group() -> Diagram:
    """r -> e = r - y -> PI (lti) -> gain -> plant (lti) -> y, fed back; r from outside."""
    T = 0.01
    d = Diagram("group")
    d.add("r", Sine(amplitude=1.0, frequency=0.5))
    d.add("e", Sum("+-"))
    d.add("pi", LTI(control.tf([1.0, 2.0], [1.0, 0.0]), dt=T, method="tustin"))
    d.add("k", Gain(0.5))
    d.add("plant", LTI(control.tf([3.0], [0.2, 1.0]), dt=T))
    d.add("out", Gain(1.0))
    d.connect("r.y", "e.u1")
    d.connect("plant.y", "e.u2")
    d.connect("e.y", "pi.u")
    d.connect("pi.y", "k.u")
    d.connect("k.y", "plant.u")
    d.connect("plant.y", "out.u")
    return d


def test_a_group_in_series_is_the_product_and_a_closed_group_the_feedback():
    d = loop_group()
    sim = Simulator(d)
    pi, plant = d.blocks["pi"].discrete_system, d.blocks["plant"].discrete_system
    series = linearize_blocks(sim, ["pi", "k", "plant"], at=0.2)
    assert [p.label for p in series.selection.inputs] == ["pi.u"]
    assert [p.label for p in series.selection.outputs] == ["plant.y"]  # read by e and out
    points = np.exp(1j * np.array([0.1, 1.0, 10.0, 100.0]) * 0.01)
    product = control.series(pi, 0.5 * plant)
    assert_same_response(series.system, product, points, rtol=1e-11)
    closed = linearize_blocks(sim, ["e", "pi", "k", "plant"], at=0.2)
    assert closed.selection.input_names == ["e.u1"]
    feedback = control.feedback(product, 1)
    assert_same_response(closed.system, feedback, points, rtol=1e-11)
    np.testing.assert_allclose(
        np.sort_complex(closed.poles()), np.sort_complex(control.poles(feedback)), atol=1e-10
    )
    margins = control.stability_margins(product)
    (found,) = series.margins().values()
    assert found.gain_crossovers[0][1] == pytest.approx(margins[1], abs=0.05)


def test_a_group_that_leaves_nothing_outputs_all_its_ports():
    d = Diagram("closed")
    d.add("c", Constant(1.0))
    d.add("g", Gain(2.0))
    d.connect("c.y", "g.u")
    lin = linearize_blocks(d, ["c", "g"], base_step=0.1)
    assert lin.selection.kind == "static" and lin.selection.output_names == ["c.y", "g.y"]
    assert lin.selection.inputs == () and lin.A.shape == (0, 0)


# -- trim ------------------------------------------------------------------------------------


def gravity_force(q1: float, q2: float, m1=1.0, m2=1.0, l1=1.0, l2=1.0, g=9.81) -> np.ndarray:
    """The end-effector force that holds the arm still at q: J(q)⁻ᵀ G(q) (docs/theory.md)."""
    c1, c12, s1, s12 = math.cos(q1), math.cos(q1 + q2), math.sin(q1), math.sin(q1 + q2)
    G = np.array([(m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12, m2 * g * l2 * c12])
    J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
    return np.linalg.solve(J.T, G)


@pytest.mark.parametrize("dt", [0.001, 0.0])
@pytest.mark.parametrize("q", [(-1.3181, 2.6362), (0.4, 1.2), (-0.2, 2.0)])
def test_trim_of_the_arm_at_rest_is_the_gravity_force(dt, q):
    arm = TwoLinkArm(m1=1.3, m2=0.8, q0=(0.0, 1.0), dt=dt, wall=False)
    fixed = {"arm.state[0]": q[0], "arm.state[1]": q[1]}
    lin = trim_blocks(wired(arm, "arm"), "arm", states=fixed, base_step=0.001)
    np.testing.assert_allclose(
        lin.point.inputs, gravity_force(*q, m1=1.3, m2=0.8), rtol=1e-10, atol=1e-10
    )
    np.testing.assert_allclose(lin.point.states_of(lin.selection)[2:], 0.0, atol=1e-10)
    assert lin.trim.largest_residual <= 1e-9
    assert lin.trim.free == ["arm.state[2]", "arm.state[3]", "Fa[0]", "Fa[1]"]


def test_trim_to_a_position_target_and_one_out_of_reach():
    arm = TwoLinkArm(dt=0.001, wall=False)
    d = wired(arm, "arm")
    lin = trim_blocks(d, "arm", outputs={"arm.x": [0.6, 0.1]})
    np.testing.assert_allclose(lin.y0[4:6], [0.6, 0.1], atol=1e-12)
    q1, q2 = lin.point.states_of(lin.selection)[:2]
    np.testing.assert_allclose(lin.point.inputs, gravity_force(q1, q2), rtol=1e-9)
    with pytest.raises(TrimError, match=r"did not converge .* the largest by .*x\[0\] - 2.6"):
        trim_blocks(d, "arm", outputs={"arm.x": [2.6, 0.0]})


def test_trim_of_a_pid_to_an_output_and_a_given_input():
    pid = PID(**PID_GAINS, dt=0.01, lower=-5.0, upper=5.0)
    lin = trim_blocks(wired(pid, "pid"), "pid", inputs={"pid.e": 0.0}, outputs={"pid.u": 2.0})
    np.testing.assert_allclose(lin.point.states_of(lin.selection), [2.0, 0.0], atol=1e-12)
    assert lin.trim.free == ["pid.state[0]", "pid.state[1]"]


# -- what is refused ---------------------------------------------------------------------------


def test_mistakes_name_the_block_and_why():
    d = loop_group()
    with pytest.raises(LinearizationError, match=r"no block called 'plnat'.*did you mean plant"):
        linearize_blocks(d, "plnat")
    d.add("user", FunctionBlock(lambda t, u: (u[0],), inputs={"u": 1}, outputs={"y": 1}))
    d.connect("plant.y", "user.u")
    with pytest.raises(LinearizationError, match=r"block 'user' \(function\) cannot be line"):
        linearize_blocks(d, ["plant", "user"])
    d.add("slow", LTI(control.tf([1.0], [1.0, 1.0]), dt=0.05))
    d.connect("k.y", "slow.u")
    with pytest.raises(LinearizationError, match=r"share one sample time: every 0.01 s .*0.05 s"):
        linearize_blocks(d, ["plant", "slow"])
    with pytest.raises(LinearizationError, match=r"t = 0.02 s is not a sample of slow"):
        linearize_blocks(d, "slow", at=0.02)
    with pytest.raises(LinearizationError, match=r"'pi.state\[3\]': block 'pi' has the states"):
        linearize_blocks(d, "pi", states={"pi.state[3]": 1.0})
    with pytest.raises(LinearizationError, match=r"'plant.u' has 1 component\(s\): give 1"):
        linearize_blocks(d, "plant", inputs={"plant.u": [1.0, 2.0]})
    with pytest.raises(LinearizationError, match=r"'e.u2' is not an input of the selection"):
        linearize_blocks(d, ["e", "pi", "k", "plant"], inputs={"e.u2": 1.0})
    with pytest.raises(LinearizationError, match=r"block 'k' is not in the selection"):
        linearize_blocks(d, "plant", inputs={"k.u": 1.0})


def test_a_block_that_branches_on_a_signal_is_refused_naming_it():
    from blocks import Block

    class Branchy(Block):
        type_name = "branchy"

        def __init__(self):
            super().__init__(inputs={"u": 1}, outputs={"y": 1})

        def output(self, t, state, inputs):
            return ((inputs[0][0] if inputs[0][0] > 0 else 0.0,),)

    d = wired(Branchy(), "b")
    with pytest.raises(LinearizationError, match=r"block 'b' \(branchy\).*output\(\) does not"):
        linearize_blocks(d, "b", base_step=0.1)
