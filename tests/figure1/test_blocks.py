"""The Figure 1 blocks one by one: parameters, refusals, fast kernels against the generic ones."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks.engine.diagram import Diagram
from blocks.engine.members import Members
from blocks.engine.simulator import Simulator
from blocks.errors import ParameterError, SimulationError
from blocks.library import (
    LTI,
    AdaptiveImpedanceController,
    Constant,
    ImpedanceFilter,
    LambdaFilter,
    Trajectory,
    TwoLinkArm,
    describe,
)
from blocks.library.arm.two_link_arm import cartesian_regressor

FIGURE1_TYPES = (
    "two_link_arm",
    "impedance_filter",
    "lambda_filter",
    "adaptive_impedance_controller",
    "trajectory",
)


@pytest.mark.parametrize("name", FIGURE1_TYPES)
def test_every_parameter_is_documented(name):
    info = describe(name)
    assert info.summary
    for p in info.parameters:
        assert p.doc, f"{name}: parameter {p.name} has no documentation"


def test_arm_initial_angles_by_inverse_kinematics():
    arm = TwoLinkArm()
    q1, q2, qd1, qd2 = arm.initial_state()
    assert (q1, q2) == pytest.approx((-1.318116, 2.636232), abs=1e-6)
    assert 0 < q2 < math.pi
    assert arm.model.pose(q1, q2).x == pytest.approx((0.5, 0.0), abs=1e-14)
    assert (qd1, qd2) == (0.0, 0.0)
    assert TwoLinkArm(q0=[0.1, 1.0]).initial_state()[:2] == (0.1, 1.0)


@pytest.mark.parametrize(
    "kwargs, text",
    [
        ({"X0": [2.5, 0.0]}, "out of reach"),
        ({"X0": [0.5, 0.0], "q0": [0.0, 1.0]}, "not both"),
        ({"q0": [0.3, 0.0]}, "singular"),
        ({"m2": -1.0}, "m2 must be positive"),
        ({"substeps": 0}, "substeps"),
    ],
)
def test_arm_refuses_bad_parameters(kwargs, text):
    with pytest.raises(ParameterError, match=text):
        TwoLinkArm(**kwargs)


def test_arm_stops_at_the_singularity_with_a_clear_error():
    d = Diagram()
    d.add("push", Constant([200.0, 0.0]))  # pulls the arm straight
    d.add("arm", TwoLinkArm(wall=False, g=0.0))
    d.connect("push.y", "arm.Fa")
    d.record("arm.q")
    with pytest.raises(SimulationError, match="singular configuration") as info:
        Simulator(d).run(5.0)
    assert info.value.block == "arm"
    assert info.value.results is not None and len(info.value.results.t) > 10


def test_arm_free_fall_conserves_energy():
    """No wall, no actuation: T + U stays constant to RK4 accuracy (a check of the dynamics)."""
    worst = 0.0
    arm = TwoLinkArm(wall=False, q0=[-1.0, 1.5], qd0=[1.0, -0.5], substeps=4)
    state = arm.initial_state()

    def energy(q1, q2, qd1, qd2):
        pose = arm.model.pose(q1, q2)
        M = np.array(arm.model.mass_matrix(pose))
        qd = np.array([qd1, qd2])
        _, x2 = pose.x
        elbow = math.sin(q1)
        return 0.5 * qd @ M @ qd + 9.81 * (1.0 * elbow + 1.0 * x2)

    e0 = energy(*state)
    for k in range(300):
        state = arm.update(k * 0.001, state, [(0.0, 0.0)])
        worst = max(worst, abs(energy(*state) - e0))
    assert worst < 1e-9 * abs(e0)


def test_arm_members_run_matches_single_runs():
    def run(ke):
        d = Diagram()
        d.add("push", Constant([5.0, 2.0]))
        d.add("arm", TwoLinkArm(ke=ke, x1e=0.52))
        d.connect("push.y", "arm.Fa")
        d.record("arm.x", "arm.F")
        return Simulator(d).run(0.3)

    both = run(Members([500.0, 2000.0]))
    for i, ke in enumerate((500.0, 2000.0)):
        one = run(ke)
        np.testing.assert_allclose(both["arm.x"][i], one["arm.x"], rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(both["arm.F"][i], one["arm.F"], rtol=1e-12, atol=1e-12)
    assert np.any(both["arm.F"][1][:, 0] < 0)


@pytest.mark.parametrize(
    "kwargs", [{"M": -1.0}, {"B": [[1, 2], [3, 4]]}, {"K": [[1, 0], [0, 0]]}, {"force_sign": "x"}]
)
def test_impedance_filter_refuses_what_is_not_positive_definite(kwargs):
    with pytest.raises(ParameterError):
        ImpedanceFilter(**kwargs)


def test_impedance_filter_is_the_transfer_function_and_its_fast_kernel_is_exact():
    f = ImpedanceFilter(M=2.0, B=10.0, K=25.0)
    s = 1j * np.array([0.1, 3.0, 50.0])
    np.testing.assert_allclose(f.system[0, 0](s), 1 / (2.0 * s**2 + 10.0 * s + 25.0), rtol=1e-12)
    np.testing.assert_allclose(f.system[0, 1](s), 0.0, atol=1e-15)
    np.testing.assert_allclose(f.system[4, 0](s), s**2 / (2.0 * s**2 + 10.0 * s + 25.0))
    assert control.dcgain(f.system[0, 0]) == pytest.approx(1 / 25.0)
    assert f.feedthrough_map == {"xa": frozenset(), "xa_dot": frozenset(),
                                 "xa_ddot": frozenset({"F_error"})}  # fmt: skip
    _same_kernels(f, [(2,)], seed=1)
    for method in ("foh", "tustin"):
        _same_kernels(ImpedanceFilter(M=2.0, B=10.0, K=25.0, method=method), [(2,)], seed=4)
    literal = ImpedanceFilter(force_sign="literal")
    assert control.dcgain(literal.system[0, 0]) == pytest.approx(-1 / 25.0)


def test_lambda_filter_is_the_paper_filter_and_its_fast_kernel_is_exact():
    f = LambdaFilter(Kp=30.0, Kv=15.0, lam=15.0)
    s = control.tf("s")
    from_e0 = control.ss2tf(f.system[0, 0])
    from_e0_dot = control.ss2tf(f.system[0, 2])
    w = 1j * np.array([0.3, 2.0, 40.0])
    np.testing.assert_allclose(from_e0(w), (30.0 / (s + 15.0))(w), rtol=1e-12)
    np.testing.assert_allclose(from_e0_dot(w), ((s + 15.0) / (s + 15.0))(w), rtol=1e-12)
    g = LambdaFilter(Kp=30.0, Kv=20.0, lam=5.0)
    np.testing.assert_allclose(control.ss2tf(g.system[0, 2])(w), ((s + 20) / (s + 5))(w))
    _same_kernels(g, [(2,), (2,)], seed=2)
    for method in ("foh", "tustin"):
        _same_kernels(LambdaFilter(Kp=30.0, Kv=20.0, lam=5.0, method=method), [(2,), (2,)], seed=5)
    with pytest.raises(ParameterError):
        LambdaFilter(lam=0.0)


def _same_kernels(block: LTI, widths, seed):
    rng = np.random.default_rng(seed)
    A, B, C, D = block.discrete_matrices  # the sampled system, as python-control gives it
    state = tuple(rng.normal(size=len(block.initial_state())))
    for _ in range(5):
        inputs = [tuple(rng.normal(size=w[0])) for w in widths]
        u = np.concatenate(inputs)
        np.testing.assert_allclose(
            np.concatenate(block.output(0.0, state, inputs)),
            C @ np.asarray(state) + D @ u,
            rtol=1e-13, atol=1e-14,
        )  # fmt: skip
        new = block.update(0.0, state, inputs)
        np.testing.assert_allclose(new, A @ np.asarray(state) + B @ u, rtol=1e-13, atol=1e-14)
        state = new


def test_trajectory_derivatives_are_exact():
    traj = Trajectory()
    out = traj.output
    for t in (0.0, 1.3, 5.0, 9.7):
        xd, xd_dot, xd_ddot = out(t, (), ())
        w1, w2 = math.pi / 10, math.pi / 5
        assert xd == pytest.approx((0.5 + 0.15 * (1 - math.cos(w1 * t)), 0.1 * math.sin(w2 * t)))
        assert xd_dot == pytest.approx((0.15 * w1 * math.sin(w1 * t), 0.1 * w2 * math.cos(w2 * t)))
        assert xd_ddot == pytest.approx(
            (0.15 * w1**2 * math.cos(w1 * t), -0.1 * w2**2 * math.sin(w2 * t))
        )
    three = Trajectory(xd=["a*t", "t**2", "1"], constants={"a": 2.0})
    assert three.output(3.0, (), ()) == ((6.0, 9.0, 1.0), (2.0, 6.0, 0.0), (0.0, 2.0, 0.0))
    with pytest.raises(ParameterError, match="unknown_name"):
        Trajectory(xd=["unknown_name*t", "0"])
    with pytest.raises(ParameterError):
        Trajectory(xd=["__import__('os')", "0"])


def test_controller_force_is_the_regressor_times_the_estimate_minus_F():
    ctrl = AdaptiveImpedanceController(Gamma=[[0.5, 0.1], [0.1, 0.7]])
    out, upd = ctrl.output, ctrl.update
    rng = np.random.default_rng(3)
    inputs = [tuple(rng.normal(size=2)) for _ in range(8)]
    inputs[4] = (-1.2, 2.3)  # q away from the singularity
    state = (0.8, 1.1)
    Fa, theta = out(0.0, state, inputs)
    assert theta == state
    xdd0, e0, e0d, v, q, qd, xdot, F = (np.array(u) for u in inputs)
    a = xdd0 - 15.0 * e0d - 30.0 * e0
    Phi = np.array(cartesian_regressor(1.0, 1.0, 9.81, q, qd, a, xdot - v))
    np.testing.assert_allclose(Fa, Phi @ state - F, rtol=1e-13)
    Gamma = np.array([[0.5, 0.1], [0.1, 0.7]])
    np.testing.assert_allclose(
        upd(0.0, state, inputs), np.array(state) - 0.001 * Gamma @ Phi.T @ v, rtol=1e-13
    )
    # the memo of Φ is keyed on the values: other inputs give other results
    other = list(inputs)
    other[3] = (0.0, 0.0)
    assert upd(0.0, state, other) == pytest.approx(state)
    with pytest.raises(ParameterError):
        AdaptiveImpedanceController(Gamma=-1.0)
