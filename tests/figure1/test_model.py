"""The arm model: generated code up to date, the paper's properties, joint vs Cartesian forms."""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest

from blocks.library.arm.generated import plant_functions, regressor_functions
from tests.figure1 import reference as R
from tests.figure1.build import SCENARIO

PARAMS = {k: SCENARIO[k] for k in ("l1", "l2", "m1", "m2", "g", "x1e", "ke", "be")}
PLANT = plant_functions(math.cos, math.sin, math.fabs, bool, wall=1.0, **PARAMS)
REG = regressor_functions(math.cos, math.sin, PARAMS["l1"], PARAMS["l2"], PARAMS["g"])
THETA = np.array([PARAMS["m1"], PARAMS["m2"]])


def random_states(n: int, seed: int = 1):
    """Joint states away from the singularities (sin q2 bounded away from 0)."""
    rng = np.random.default_rng(seed)
    q1 = rng.uniform(-np.pi, np.pi, n)
    q2 = rng.uniform(0.3, np.pi - 0.3, n) * rng.choice([-1, 1], n)
    qd = rng.normal(0, 2, (n, 2))
    return np.column_stack([q1, q2, qd])


def mat(entries) -> np.ndarray:
    return np.array(entries, dtype=float).reshape(2, 2)


def test_generated_files_are_what_codegen_writes():
    pytest.importorskip("sympy")
    from blocks.library.arm import codegen

    for path, text in codegen.generate().items():
        assert path.read_text() == text, (
            f"{path} is stale: run python -m blocks.library.arm.codegen"
        )


def test_run_time_code_does_not_need_sympy():
    code = "import sys, blocks.library; assert 'sympy' not in sys.modules"
    subprocess.run([__import__("sys").executable, "-c", code], check=True)


def test_matrices_match_model_md_typed_by_hand():
    for q1, q2, qd1, qd2 in random_states(20):
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        M, C, G = R.joint_model(q, qd, PARAMS["m1"], PARAMS["m2"], SCENARIO)
        np.testing.assert_allclose(mat(PLANT.mass_matrix(q1, q2)), M, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(mat(PLANT.coriolis_matrix(*q, *qd)), C, atol=1e-12)
        np.testing.assert_allclose(PLANT.gravity_vector(q1, q2), G, atol=1e-12)
        np.testing.assert_allclose(mat(PLANT.jacobian(q1, q2)), R.jacobian(q, SCENARIO), atol=1e-14)
        np.testing.assert_allclose(
            mat(PLANT.jacobian_dot(*q, *qd)), R.jacobian_rate(q, qd, SCENARIO), atol=1e-12
        )
        np.testing.assert_allclose(PLANT.position(q1, q2), R.forward_kinematics(q, SCENARIO))


def test_cartesian_inertia_is_symmetric_positive_definite():
    for q1, q2, qd1, qd2 in random_states(200, seed=2):
        H, _, _ = R.cartesian_model(np.array([q1, q2]), np.array([qd1, qd2]), 1.0, 1.0, SCENARIO)
        M = mat(PLANT.mass_matrix(q1, q2))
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
        # the joint-space form from the generated code, exactly (Ṁ analytically: ∂M/∂q2 q̇2)
        s2 = math.sin(q2)
        Mdot = -PARAMS["m2"] * PARAMS["l1"] * PARAMS["l2"] * s2 * qd2 * np.array([[2, 1], [1, 0]])
        C = mat(PLANT.coriolis_matrix(q1, q2, qd1, qd2))
        assert abs(z @ (Mdot - 2 * C) @ z) < 1e-12


def test_regressor_is_linear_in_theta_joint_and_cartesian():
    rng = np.random.default_rng(4)
    for q1, q2, qd1, qd2 in random_states(100, seed=4):
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        alpha, beta, a, r = rng.normal(size=(4, 2))
        theta = rng.uniform(0.2, 3.0, 2)
        M, C, G = R.joint_model(q, qd, *theta, SCENARIO)
        Y = mat(REG.regressor(q1, q2, qd1, qd2, *alpha, *beta))
        np.testing.assert_allclose(Y @ theta, M @ alpha + C @ beta + G, rtol=1e-11, atol=1e-11)
        # Φθ = H a + Cx (ẋ − v) + gx, r standing for ẋ − v
        H, Cx, gx = R.cartesian_model(q, qd, *theta, SCENARIO)
        Phi = mat(REG.cartesian_regressor(q1, q2, qd1, qd2, *a, *r))
        np.testing.assert_allclose(Phi @ theta, H @ a + Cx @ r + gx, rtol=1e-8, atol=1e-8)


def test_joint_and_cartesian_dynamics_agree():
    """q̈ of the generated forward dynamics gives ẍ = J q̈ + J̇ q̇ with H ẍ + Cx ẋ + gx = Fa + F."""
    rng = np.random.default_rng(5)
    for q1, q2, qd1, qd2 in random_states(100, seed=5):
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        Fa = rng.normal(0, 5, 2)
        _, _, qdd1, qdd2 = PLANT.derivatives(q1, q2, qd1, qd2, *Fa)
        J = R.jacobian(q, SCENARIO)
        xdd = J @ np.array([qdd1, qdd2]) + R.jacobian_rate(q, qd, SCENARIO) @ qd
        x, xdot = R.forward_kinematics(q, SCENARIO), J @ qd
        F = R.wall_force(x, xdot, SCENARIO)
        H, Cx, gx = R.cartesian_model(q, qd, PARAMS["m1"], PARAMS["m2"], SCENARIO)
        np.testing.assert_allclose(H @ xdd + Cx @ xdot + gx, Fa + F, rtol=1e-8, atol=1e-8)
        outs = PLANT.outputs(q1, q2, qd1, qd2)
        np.testing.assert_allclose(outs[0:2], x, atol=1e-14)
        np.testing.assert_allclose(outs[2:4], xdot, atol=1e-13)
        np.testing.assert_allclose(outs[4:6], F, atol=1e-10)


def test_wall_force_is_the_force_on_the_end_effector():
    assert PLANT.wall_force(0.64, 1.0) == (0.0, 0.0)  # not touching
    f1, f2 = PLANT.wall_force(0.66, 0.2)  # 1 cm inside, moving in
    assert f1 == pytest.approx(-(10.0 * 0.2 + 1000.0 * 0.01))
    assert f2 == 0.0
    off = plant_functions(math.cos, math.sin, math.fabs, bool, wall=0.0, **PARAMS)
    assert off.wall_force(0.66, 0.2)[0] == 0.0


def test_member_arrays_give_the_float_results():
    states = random_states(7, seed=6)
    Fa = np.random.default_rng(6).normal(size=(7, 2))
    vec = plant_functions(np.cos, np.sin, np.abs, np.any, wall=1.0, **PARAMS)
    got = vec.advance(*states.T, *Fa.T, 0.001, 2, 1e-3)
    for i in range(7):
        one = PLANT.advance(*states[i], *Fa[i], 0.001, 2, 1e-3)
        np.testing.assert_allclose([c[i] for c in got], one, rtol=1e-15, atol=1e-15)


