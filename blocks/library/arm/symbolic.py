"""The two-link arm of Figure 1 as a symbolic model: the one source of truth of its equations.

Two links of length l1, l2 (m) in a vertical plane, point masses m1, m2 (kg) at
their distal ends, gravity g (m/s²) along −x2, no friction; q1 from the +x1 axis,
q2 relative to link 1 (rad). The mass matrix comes from the kinetic energy, the
Coriolis matrix from its Christoffel symbols (so that Ṁ − 2C is skew-symmetric)
and the gravity vector from the potential energy, so nothing here is typed in
twice. The wall is the paper's: F1 = −(be ẋ1 + ke (x1 − x1e)) while x1 ≥ x1e,
the force the wall exerts *on* the end effector (N).

This module needs sympy; it is read by :mod:`blocks.library.arm.codegen` and
the tests, never at run time.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

q1, q2, qd1, qd2 = sp.symbols("q1 q2 qd1 qd2", real=True)
l1, l2, m1, m2, g = sp.symbols("l1 l2 m1 m2 g", positive=True)
x1e, ke, be, wall = sp.symbols("x1e ke be wall", real=True)
Fa1, Fa2 = sp.symbols("Fa1 Fa2", real=True)
a1, a2, b1, b2 = sp.symbols("a1 a2 b1 b2", real=True)  # alpha, beta of the regressor

q = sp.Matrix([q1, q2])
qd = sp.Matrix([qd1, qd2])
theta = sp.Matrix([m1, m2])  # the parameters the controller adapts (the paper's Property 2)


@cache
def elbow_position() -> sp.Matrix:
    """Position of mass 1, the elbow (m)."""
    return sp.Matrix([l1 * sp.cos(q1), l1 * sp.sin(q1)])


@cache
def position() -> sp.Matrix:
    """End-effector position x(q) (m)."""
    return elbow_position() + sp.Matrix([l2 * sp.cos(q1 + q2), l2 * sp.sin(q1 + q2)])


@cache
def jacobian() -> sp.Matrix:
    """J(q) = ∂x/∂q (m/rad)."""
    return position().jacobian(q)


@cache
def jacobian_dot() -> sp.Matrix:
    """J̇(q, q̇) = Σ_k ∂J/∂q_k q̇_k (m/(rad·s))."""
    J = jacobian()
    return sp.simplify(sum((J.diff(qk) * qdk for qk, qdk in zip(q, qd, strict=True)), sp.zeros(2)))


@cache
def kinetic_energy() -> sp.Expr:
    """T = ½ m1 |ṗ1|² + ½ m2 |ṗ2|² (J)."""
    v1 = elbow_position().jacobian(q) * qd
    v2 = position().jacobian(q) * qd
    return sp.Rational(1, 2) * (m1 * (v1.T * v1)[0] + m2 * (v2.T * v2)[0])


@cache
def potential_energy() -> sp.Expr:
    """U = g (m1 p1_2 + m2 p2_2) (J)."""
    return g * (m1 * elbow_position()[1] + m2 * position()[1])


@cache
def mass_matrix() -> sp.Matrix:
    """M(q, θ) = ∂²T/∂q̇² (kg·m²)."""
    T = kinetic_energy()
    return sp.hessian(T, qd).applyfunc(lambda e: sp.factor_terms(sp.trigsimp(sp.expand(e))))


@cache
def coriolis_matrix() -> sp.Matrix:
    """C(q, q̇, θ) from the Christoffel symbols of M (kg·m²/s); Ṁ − 2C is skew."""
    M = mass_matrix()
    C = sp.zeros(2)
    for i in range(2):
        for j in range(2):
            C[i, j] = sum(
                sp.Rational(1, 2)
                * (M[i, j].diff(q[k]) + M[i, k].diff(q[j]) - M[j, k].diff(q[i]))
                * qd[k]
                for k in range(2)
            )
    return C.applyfunc(lambda e: sp.factor_terms(sp.expand(e)))


@cache
def gravity_vector() -> sp.Matrix:
    """G(q, θ) = ∂U/∂q (N·m)."""
    return sp.simplify(sp.Matrix([potential_energy()]).jacobian(q).T)


def contact_force(x1: sp.Expr, x1_dot: sp.Expr) -> sp.Matrix:
    """The wall's force law while the end effector touches it (N), without the switch.

    F1 = −wall (be ẋ1 + ke (x1 − x1e)), F2 = 0, ``wall`` = 1 (on) or 0 (off). The
    continuous arm multiplies it by its contact mode, switched at located events, so
    that its right-hand side is smooth between them.
    """
    return sp.Matrix([-wall * (be * x1_dot + ke * (x1 - x1e)), 0])


def wall_force(x1: sp.Expr, x1_dot: sp.Expr) -> sp.Matrix:
    """Contact force of the wall on the end effector (N): the contact force while x1 ≥ x1e."""
    inside = sp.Piecewise((1, x1 - x1e >= 0), (0, True))
    return inside * contact_force(x1, x1_dot)


@cache
def regressor() -> sp.Matrix:
    """Y(q, q̇, α, β) with Y θ = M α + C β + G, linear in θ = [m1, m2] (units of torque/kg)."""
    alpha = sp.Matrix([a1, a2])
    beta = sp.Matrix([b1, b2])
    tau = mass_matrix() * alpha + coriolis_matrix() * beta + gravity_vector()
    Y = tau.jacobian(theta)
    if (Y * theta - tau).applyfunc(sp.expand) != sp.zeros(2, 1):
        raise AssertionError("the dynamics are not linear in theta")
    return Y.applyfunc(lambda e: sp.factor_terms(sp.expand(e)))


@dataclass(frozen=True)
class ArmModel:
    """Every expression of the model, built once."""

    position: sp.Matrix
    jacobian: sp.Matrix
    jacobian_dot: sp.Matrix
    mass_matrix: sp.Matrix
    coriolis_matrix: sp.Matrix
    gravity_vector: sp.Matrix
    regressor: sp.Matrix


def build_model() -> ArmModel:
    """The model's expressions (takes a few seconds: sympy simplifies)."""
    return ArmModel(
        position=position(),
        jacobian=jacobian(),
        jacobian_dot=jacobian_dot(),
        mass_matrix=mass_matrix(),
        coriolis_matrix=coriolis_matrix(),
        gravity_vector=gravity_vector(),
        regressor=regressor(),
    )
