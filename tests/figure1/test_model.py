"""The arm's closed form: the Lagrangian derivation, the paper's properties, joint vs Cartesian."""

from __future__ import annotations

import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from blocks.library.arm import two_link_arm
from blocks.library.arm.two_link_arm import ArmModel, TwoLinkArm, cartesian_regressor
from tests.figure1 import reference as R
from tests.figure1.build import SCENARIO

PARAMS = {k: SCENARIO[k] for k in ("l1", "l2", "m1", "m2", "g", "x1e", "ke", "be")}
MODEL = ArmModel(*(PARAMS[k] for k in ("l1", "l2", "m1", "m2", "g")))
THETA = np.array([PARAMS["m1"], PARAMS["m2"]])


def random_states(n: int, seed: int = 1):
    """Joint states away from the singularities (sin q2 bounded away from 0)."""
    rng = np.random.default_rng(seed)
    q1 = rng.uniform(-np.pi, np.pi, n)
    q2 = rng.uniform(0.3, np.pi - 0.3, n) * rng.choice([-1, 1], n)
    qd = rng.normal(0, 2, (n, 2))
    return np.column_stack([q1, q2, qd])


def phi(q, qd, a, r) -> np.ndarray:
    return np.array(cartesian_regressor(PARAMS["l1"], PARAMS["l2"], PARAMS["g"], q, qd, a, r))


# -- the closed form against the Lagrangian, symbolically ---------------------------------------


@pytest.fixture
def symbolic(monkeypatch):
    """sympy, the Lagrangian oracle, and the closed form evaluated on its symbols."""
    sp = pytest.importorskip("sympy")
    from tests.figure1 import lagrangian as L

    # the closed form calls ops.cos and ops.sin only: sympy's stand in for them here
    monkeypatch.setattr(two_link_arm, "ops", SimpleNamespace(cos=sp.cos, sin=sp.sin))
    model = ArmModel(L.l1, L.l2, L.m1, L.m2, L.g)
    return SimpleNamespace(sp=sp, L=L, model=model, pose=model.pose(L.q1, L.q2))


def vanishes(sp, expression) -> bool:
    """Whether a trigonometric expression is identically zero."""
    return sp.simplify(sp.expand(sp.expand_trig(expression))) == 0


def assert_equal_matrices(sp, name, closed, derived):
    closed = sp.Matrix(closed)
    assert closed.shape == derived.shape, name
    for (i, j), e in np.ndenumerate(np.array(closed - derived, dtype=object)):
        assert vanishes(sp, e), f"{name}[{i + 1},{j + 1}]: {closed[i, j]} != {derived[i, j]}"


def test_the_closed_form_is_the_lagrangian_derivation(symbolic):
    sp, L, model, p = symbolic.sp, symbolic.L, symbolic.model, symbolic.pose
    qd, alpha, beta = (L.qd1, L.qd2), (L.a1, L.a2), (L.b1, L.b2)
    assert_equal_matrices(sp, "x", p.x, L.position())
    assert_equal_matrices(sp, "J", p.J, L.jacobian())
    assert vanishes(sp, model.jacobian_determinant(L.q2) - L.jacobian().det())
    assert_equal_matrices(sp, "J̇", model.jacobian_rate(p, *qd), L.jacobian_dot())
    assert_equal_matrices(sp, "M", model.mass_matrix(p), L.mass_matrix())
    assert_equal_matrices(sp, "C", model.coriolis_matrix(p, *qd), L.coriolis_matrix())
    assert_equal_matrices(sp, "G", model.gravity(p), L.gravity_vector())
    assert_equal_matrices(sp, "Mα+Cβ+G", model.joint_torque(p, qd, alpha, beta), L.joint_torque())


def test_the_forward_dynamics_solve_the_lagrangian_equations(symbolic):
    """M q̈ + C q̇ + G = Jᵀ F for the closed form's q̈, with M, C, G, J the oracle's."""
    sp, L, model, p = symbolic.sp, symbolic.L, symbolic.model, symbolic.pose
    F = sp.symbols("F1 F2", real=True)
    qdd = sp.Matrix(model.joint_acceleration(p, L.qd1, L.qd2, *F))
    residual = L.mass_matrix() * qdd + L.coriolis_matrix() * L.qd + L.gravity_vector()
    residual -= L.jacobian().T * sp.Matrix(F)
    for e in residual:
        assert vanishes(sp, sp.together(e))


def test_Mdot_minus_2C_is_skew_symmetric(symbolic):
    """zᵀ(Ṁ − 2C)z = 0 for all z: Ṁ − 2C plus its transpose vanishes (Ṁ from the closed M)."""
    sp, L, model, p = symbolic.sp, symbolic.L, symbolic.model, symbolic.pose
    M = sp.Matrix(model.mass_matrix(p))
    Mdot = M.diff(L.q1) * L.qd1 + M.diff(L.q2) * L.qd2
    N = Mdot - 2 * sp.Matrix(model.coriolis_matrix(p, L.qd1, L.qd2))
    assert_equal_matrices(sp, "N + Nᵀ", N + N.T, sp.zeros(2))


def test_the_dynamics_are_linear_in_theta(symbolic):
    """M α + C β + G = Y θ, Y's columns the closed form at θ = e1, e2: the oracle's regressor."""
    sp, L, model, p = symbolic.sp, symbolic.L, symbolic.model, symbolic.pose
    qd, alpha, beta = (L.qd1, L.qd2), (L.a1, L.a2), (L.b1, L.b2)
    columns = [
        sp.Matrix(model._replace(m1=e1, m2=e2).joint_torque(p, qd, alpha, beta))
        for e1, e2 in ((1, 0), (0, 1))
    ]
    Y = sp.Matrix.hstack(*columns)
    assert_equal_matrices(sp, "Y", Y, L.regressor())
    assert_equal_matrices(sp, "Yθ", Y * L.theta, sp.Matrix(model.joint_torque(p, qd, alpha, beta)))


def test_run_time_code_does_not_need_sympy():
    code = "import sys, blocks.library; assert 'sympy' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# -- against model.md typed in by hand (tests/figure1/reference.py), numerically ----------------


def test_matrices_match_model_md_typed_by_hand():
    for q1, q2, qd1, qd2 in random_states(20):
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        M, C, G = R.joint_model(q, qd, PARAMS["m1"], PARAMS["m2"], SCENARIO)
        p = MODEL.pose(q1, q2)
        np.testing.assert_allclose(MODEL.mass_matrix(p), M, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(MODEL.coriolis_matrix(p, qd1, qd2), C, atol=1e-12)
        np.testing.assert_allclose(MODEL.gravity(p), G, atol=1e-12)
        np.testing.assert_allclose(p.J, R.jacobian(q, SCENARIO), atol=1e-14)
        np.testing.assert_allclose(
            MODEL.jacobian_rate(p, qd1, qd2), R.jacobian_rate(q, qd, SCENARIO), atol=1e-12
        )
        np.testing.assert_allclose(p.x, R.forward_kinematics(q, SCENARIO))


def test_cartesian_inertia_is_symmetric_positive_definite():
    for q1, q2, qd1, qd2 in random_states(200, seed=2):
        H, _, _ = R.cartesian_model(np.array([q1, q2]), np.array([qd1, qd2]), 1.0, 1.0, SCENARIO)
        M = np.array(MODEL.mass_matrix(MODEL.pose(q1, q2)))
        np.testing.assert_allclose(M, M.T, atol=0)
        assert np.linalg.eigvalsh(M).min() > 0
        np.testing.assert_allclose(H, H.T, rtol=1e-9, atol=1e-9)
        assert np.linalg.eigvalsh((H + H.T) / 2).min() > 0


def test_skew_symmetry_of_Hdot_minus_2Cx():
    """zᵀ(Ḣ − 2Cx)z = 0, Ḣ by a central difference along the motion (Property 1)."""
    rng = np.random.default_rng(3)
    for q1, q2, qd1, qd2 in random_states(50, seed=3):
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        h = 1e-6
        Hp = R.cartesian_model(q + h * qd, qd, 1.0, 1.0, SCENARIO)[0]
        Hm = R.cartesian_model(q - h * qd, qd, 1.0, 1.0, SCENARIO)[0]
        Hdot = (Hp - Hm) / (2 * h)
        _, Cx, _ = R.cartesian_model(q, qd, 1.0, 1.0, SCENARIO)
        z = rng.normal(size=2)
        scale = np.abs(Hdot).max() + np.abs(Cx).max()
        assert abs(z @ (Hdot - 2 * Cx) @ z) < 1e-6 * scale * (z @ z)
        # the joint-space form of the closed form, in floats (Ṁ analytically: ∂M/∂q2 q̇2)
        s2 = math.sin(q2)
        Mdot = -PARAMS["m2"] * PARAMS["l1"] * PARAMS["l2"] * s2 * qd2 * np.array([[2, 1], [1, 0]])
        C = np.array(MODEL.coriolis_matrix(MODEL.pose(q1, q2), qd1, qd2))
        assert abs(z @ (Mdot - 2 * C) @ z) < 1e-12


def test_regressor_is_linear_in_theta_joint_and_cartesian():
    rng = np.random.default_rng(4)
    for q1, q2, qd1, qd2 in random_states(100, seed=4):
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        alpha, beta, a, r = rng.normal(size=(4, 2))
        theta = rng.uniform(0.2, 3.0, 2)
        M, C, G = R.joint_model(q, qd, *theta, SCENARIO)
        units = [MODEL._replace(m1=e1, m2=e2) for e1, e2 in ((1.0, 0.0), (0.0, 1.0))]
        p = MODEL.pose(q1, q2)
        Y = np.column_stack([u.joint_torque(p, (qd1, qd2), alpha, beta) for u in units])
        np.testing.assert_allclose(Y @ theta, M @ alpha + C @ beta + G, rtol=1e-11, atol=1e-11)
        # Φθ = H a + Cx (ẋ − v) + gx, r standing for ẋ − v
        H, Cx, gx = R.cartesian_model(q, qd, *theta, SCENARIO)
        Phi = phi((q1, q2), (qd1, qd2), tuple(a), tuple(r))
        np.testing.assert_allclose(Phi @ theta, H @ a + Cx @ r + gx, rtol=1e-8, atol=1e-8)


def test_joint_and_cartesian_dynamics_agree():
    """The arm's q̈ gives ẍ = J q̈ + J̇ q̇ with H ẍ + Cx ẋ + gx = Fa + F, F the wall's."""
    rng = np.random.default_rng(5)
    arm = TwoLinkArm(**PARAMS)
    for q1, q2, qd1, qd2 in random_states(100, seed=5):
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        Fa = rng.normal(0, 5, 2)
        _, _, qdd1, qdd2 = arm._sampled_rates((q1, q2, qd1, qd2), *Fa)
        J = R.jacobian(q, SCENARIO)
        xdd = J @ np.array([qdd1, qdd2]) + R.jacobian_rate(q, qd, SCENARIO) @ qd
        x, xdot = R.forward_kinematics(q, SCENARIO), J @ qd
        F = R.wall_force(x, xdot, SCENARIO)
        H, Cx, gx = R.cartesian_model(q, qd, PARAMS["m1"], PARAMS["m2"], SCENARIO)
        np.testing.assert_allclose(H @ xdd + Cx @ xdot + gx, Fa + F, rtol=1e-8, atol=1e-8)
        _, _, x_out, xdot_out, F_out = arm.output(0.0, (q1, q2, qd1, qd2), [tuple(Fa)])
        np.testing.assert_allclose(x_out, x, atol=1e-14)
        np.testing.assert_allclose(xdot_out, xdot, atol=1e-13)
        np.testing.assert_allclose(F_out, F, atol=1e-10)


def test_wall_force_is_the_force_on_the_end_effector():
    arm = TwoLinkArm(**PARAMS)
    assert arm._sampled_force((0.64, 0.0), (1.0, 0.0)) == 0.0  # not touching
    f1 = arm._sampled_force((0.66, 0.0), (0.2, 0.0))  # 1 cm inside, moving in
    assert f1 == pytest.approx(-(10.0 * 0.2 + 1000.0 * 0.01))
    off = TwoLinkArm(wall=False, **PARAMS)
    assert off._sampled_force((0.66, 0.0), (0.2, 0.0)) == 0.0


def test_member_arrays_give_the_float_results():
    """One advance of 7 members at once is, member by member, the advance of each alone."""
    states = random_states(7, seed=6)
    Fa = np.random.default_rng(6).normal(size=(7, 2))
    arm = TwoLinkArm(**PARAMS)
    got = arm.update(0.0, tuple(states.T), [tuple(Fa.T)])
    for i in range(7):
        one = arm.update(0.0, tuple(states[i]), [tuple(Fa[i])])
        assert [c[i] for c in got] == list(one)  # bit for bit
