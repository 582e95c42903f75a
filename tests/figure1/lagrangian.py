"""The two-link arm derived from its Lagrangian with sympy: the oracle of the closed form.

Two links of length l1, l2 (m) in a vertical plane, point masses m1, m2 (kg) at
their distal ends, gravity g (m/s²) along −x2, no friction; q1 from the +x1 axis,
q2 relative to link 1 (rad). M is the Hessian of the kinetic energy in q̇, C comes
from M's Christoffel symbols, G is the gradient of the potential energy, and the
regressor Y is the Jacobian in θ = (m1, m2) of M α + C β + G. Nothing here is
typed in from docs/theory.md: tests/figure1/test_model.py checks that the
closed form the block runs (:class:`blocks.library.arm.two_link_arm.ArmModel`)
is this, symbolically. Needs sympy (a test dependency, never imported at run time).
"""

from __future__ import annotations

from functools import cache

import sympy as sp

q1, q2, qd1, qd2 = sp.symbols("q1 q2 qd1 qd2", real=True)
l1, l2, m1, m2, g = sp.symbols("l1 l2 m1 m2 g", positive=True)
a1, a2, b1, b2 = sp.symbols("a1 a2 b1 b2", real=True)  # α, β of the regressor

q = sp.Matrix([q1, q2])
qd = sp.Matrix([qd1, qd2])
theta = sp.Matrix([m1, m2])  # the parameters the controller adapts (the paper's Property 2)


def elbow_position() -> sp.Matrix:
    """Position of mass 1, the elbow (m)."""
    return sp.Matrix([l1 * sp.cos(q1), l1 * sp.sin(q1)])


def position() -> sp.Matrix:
    """End-effector position x(q) (m), mass 2."""
    return elbow_position() + sp.Matrix([l2 * sp.cos(q1 + q2), l2 * sp.sin(q1 + q2)])


def jacobian() -> sp.Matrix:
    """J(q) = ∂x/∂q (m/rad)."""
    return position().jacobian(q)


def jacobian_dot() -> sp.Matrix:
    """J̇(q, q̇) = Σ_k ∂J/∂q_k q̇_k (m/(rad·s))."""
    J = jacobian()
    return sum((J.diff(qk) * qdk for qk, qdk in zip(q, qd, strict=True)), sp.zeros(2))


@cache
def mass_matrix() -> sp.Matrix:
    """M(q, θ) = ∂²T/∂q̇², T = ½ m1 |ṗ1|² + ½ m2 |ṗ2|² (kg·m²)."""
    v1 = elbow_position().jacobian(q) * qd
    v2 = position().jacobian(q) * qd
    T = sp.Rational(1, 2) * (m1 * (v1.T * v1)[0] + m2 * (v2.T * v2)[0])
    return sp.hessian(T, qd).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))


@cache
def coriolis_matrix() -> sp.Matrix:
    """C(q, q̇, θ) from the Christoffel symbols of M (kg·m²/s)."""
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
    return C


def gravity_vector() -> sp.Matrix:
    """G(q, θ) = ∂U/∂q, U = g (m1 p1_2 + m2 p2_2) (N·m)."""
    U = g * (m1 * elbow_position()[1] + m2 * position()[1])
    return sp.Matrix([U]).jacobian(q).T


def joint_torque() -> sp.Matrix:
    """M α + C β + G (N·m), α, β the symbols a1, a2 and b1, b2."""
    alpha, beta = sp.Matrix([a1, a2]), sp.Matrix([b1, b2])
    return mass_matrix() * alpha + coriolis_matrix() * beta + gravity_vector()


def regressor() -> sp.Matrix:
    """Y(q, q̇, α, β) = ∂(M α + C β + G)/∂θ (torque per kg)."""
    return joint_torque().jacobian(theta)
