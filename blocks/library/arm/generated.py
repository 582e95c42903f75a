"""The two-link arm in straight-line code: GENERATED, do not edit.

Written by ``python -m blocks.library.arm.codegen`` from
:mod:`blocks.library.arm.symbolic`. Each factory takes the backend's ``cos``
and ``sin`` (``math`` for Python floats, numpy for member arrays) and the
physical parameters, and returns closures of plain arithmetic; every result
is a tuple. Joint angles in rad, lengths in m, masses in kg, forces in N.
"""

# ruff: noqa
# fmt: off
from types import SimpleNamespace


def plant_functions(cos, sin, fabs, any_true, l1, l2, m1, m2, g, x1e, ke, be, wall):
    """The arm with its wall: kinematics, dynamics, outputs and the RK4 advance."""
    k0 = l1*l1
    k1 = l2*l2*m2
    k2 = l2*m2
    det_scale = l1*l2

    def position(q1, q2):
        """End-effector position (x1, x2), m."""
        c1 = cos(q1)
        s1 = sin(q1)
        c12 = cos(q1 + q2)
        s12 = sin(q1 + q2)
        return (c1*l1 + c12*l2, l1*s1 + l2*s12)

    def jacobian(q1, q2):
        """J(q) row-major (J11, J12, J21, J22), m/rad."""
        c1 = cos(q1)
        s1 = sin(q1)
        c12 = cos(q1 + q2)
        s12 = sin(q1 + q2)
        t0 = l2*s12
        t1 = c12*l2
        return (-l1*s1 - t0, -t0, c1*l1 + t1, t1)

    def jacobian_dot(q1, q2, qd1, qd2):
        """J̇(q, q̇) row-major, m/(rad·s)."""
        c1 = cos(q1)
        s1 = sin(q1)
        c12 = cos(q1 + q2)
        s12 = sin(q1 + q2)
        t0 = l1*qd1
        t1 = c12*l2
        t2 = qd1 + qd2
        t3 = l2*s12
        return (-c1*t0 - qd1*t1 - qd2*t1, -t1*t2, -qd1*t3 - qd2*t3 - s1*t0, -t2*t3)

    def det_jacobian(q1, q2):
        """det J(q), m²."""
        s2 = sin(q2)
        return (l1*l2*s2,)

    def mass_matrix(q1, q2):
        """M(q) row-major, kg·m²."""
        c2 = cos(q2)
        t2 = c2*l1
        t4 = k2*(l2 + t2)
        return (k0*m1 + k0*m2 + k1 + 2.0*k2*t2, t4, t4, k1)

    def coriolis_matrix(q1, q2, qd1, qd2):
        """C(q, q̇) row-major (Christoffel form), kg·m²/s."""
        s2 = sin(q2)
        t0 = l1*l2*m2*s2
        return (-qd2*t0, -t0*(qd1 + qd2), qd1*t0, 0.0)

    def gravity_vector(q1, q2):
        """G(q), N·m."""
        c1 = cos(q1)
        c12 = cos(q1 + q2)
        t0 = c1*l1
        t1 = c12*l2
        return (g*(m1*t0 + m2*(t0 + t1)), g*m2*t1)

    def wall_force(x1, x1_dot):
        """Force of the wall on the end effector (F1, F2), N."""
        t0 = x1 - x1e
        return (-wall*(be*x1_dot + ke*t0)*(t0 >= 0.0), 0.0)

    def outputs(q1, q2, qd1, qd2):
        """(x1, x2, ẋ1, ẋ2, F1, F2): position (m), velocity (m/s), contact force (N)."""
        c1 = cos(q1)
        s1 = sin(q1)
        c12 = cos(q1 + q2)
        s12 = sin(q1 + q2)
        t0 = c12*l2
        t1 = c1*l1 + t0
        t2 = l2*s12
        t3 = l1*s1 + t2
        t4 = qd1*t3 + qd2*t2
        t5 = t1 - x1e
        return (t1, t3, -t4, qd1*t1 + qd2*t0, wall*(be*t4 - ke*t5)*(t5 >= 0.0), 0.0)

    def derivatives(q1, q2, qd1, qd2, Fa1, Fa2):
        """(q̇1, q̇2, q̈1, q̈2) with τ = Jᵀ Fa, the wall acting: M q̈ + C q̇ + G = Jᵀ(Fa + F)."""
        c1 = cos(q1)
        s1 = sin(q1)
        c2 = cos(q2)
        s2 = sin(q2)
        c12 = cos(q1 + q2)
        s12 = sin(q1 + q2)
        t0 = c2*l1
        t1 = l2 + t0
        t3 = k0*m1 + k0*m2 + l2*l2*m2 + 2.0*l2*m2*t0
        t4 = 1.0/(m2*t1*t1 - t3)
        t5 = l1*m2*s2
        t6 = c1*l1
        t7 = c12*l2 + t6
        t8 = t7 - x1e
        t9 = l2*s12
        t10 = l1*s1 + t9
        t11 = be*(qd1*t10 + qd2*t9) - ke*t8
        t12 = wall*(t8 >= 0.0)
        t13 = Fa1 + t11*t12
        t14 = -Fa2*c12 + c12*g*m2 + qd1*qd1*t5 + s12*t13
        t15 = l2*qd2*t5
        t16 = Fa2*t7 - g*(m1*t6 + m2*t7) + qd1*t15 + t15*(qd1 + qd2)
        return (qd1, qd2, -t4*(t1*t14 - t10*(Fa1 + t11*t12) + t16), t4*(m2*t1*(-t10*t13 + t16) + t14*t3)/(l2*m2))

    def contact_force(x1, x1_dot):
        """The wall's force law in contact (F1, F2), N, without the switch at x1 = x1e."""
        return (-wall*(be*x1_dot + ke*(x1 - x1e)), 0.0)

    def dynamics(q1, q2, qd1, qd2, F1, F2):
        """(q̇1, q̇2, q̈1, q̈2) driven by the total end-effector force F: M q̈ + C q̇ + G = Jᵀ F."""
        c1 = cos(q1)
        s1 = sin(q1)
        c2 = cos(q2)
        s2 = sin(q2)
        c12 = cos(q1 + q2)
        s12 = sin(q1 + q2)
        t0 = c2*l1
        t1 = l2 + t0
        t3 = k0*m1 + k0*m2 + l2*l2*m2 + 2.0*l2*m2*t0
        t4 = 1.0/(m2*t1*t1 - t3)
        t5 = l1*m2*s2
        t6 = F1*s12 - F2*c12 + c12*g*m2 + qd1*qd1*t5
        t7 = l2*qd2*t5
        t8 = c1*l1
        t9 = c12*l2 + t8
        t10 = -F1*(l1*s1 + l2*s12) + F2*t9 - g*(m1*t8 + m2*t9) + qd1*t7 + t7*(qd1 + qd2)
        return (qd1, qd2, -t4*(t1*t6 + t10), t4*(m2*t1*t10 + t3*t6)/(l2*m2))

    def advance(q1, q2, qd1, qd2, Fa1, Fa2, h, substeps, min_det):
        """The state after h seconds with Fa held: ``substeps`` classical RK4 steps.

        Returns None when |det J| fell below ``min_det`` after some substep, or
        changed sign (the arm passed through a singular configuration within one).
        """
        det0 = det_scale * sin(q2)
        step = h / substeps
        half = 0.5 * step
        sixth = step / 6.0
        for _ in range(substeps):
            c1 = cos(q1)
            s1 = sin(q1)
            c2 = cos(q2)
            s2 = sin(q2)
            c12 = cos(q1 + q2)
            s12 = sin(q1 + q2)
            t0 = c2*l1
            t1 = l2 + t0
            t3 = k0*m1 + k0*m2 + l2*l2*m2 + 2.0*l2*m2*t0
            t4 = 1.0/(m2*t1*t1 - t3)
            t5 = l1*m2*s2
            t6 = c1*l1
            t7 = c12*l2 + t6
            t8 = t7 - x1e
            t9 = l2*s12
            t10 = l1*s1 + t9
            t11 = be*(qd1*t10 + qd2*t9) - ke*t8
            t12 = wall*(t8 >= 0.0)
            t13 = Fa1 + t11*t12
            t14 = -Fa2*c12 + c12*g*m2 + qd1*qd1*t5 + s12*t13
            t15 = l2*qd2*t5
            t16 = Fa2*t7 - g*(m1*t6 + m2*t7) + qd1*t15 + t15*(qd1 + qd2)
            k1_1 = qd1
            k1_2 = qd2
            k1_3 = -t4*(t1*t14 - t10*(Fa1 + t11*t12) + t16)
            k1_4 = t4*(m2*t1*(-t10*t13 + t16) + t14*t3)/(l2*m2)
            y1 = q1 + half * k1_1
            y2 = q2 + half * k1_2
            y3 = qd1 + half * k1_3
            y4 = qd2 + half * k1_4
            c1 = cos(y1)
            s1 = sin(y1)
            c2 = cos(y2)
            s2 = sin(y2)
            c12 = cos(y1 + y2)
            s12 = sin(y1 + y2)
            t0 = c2*l1
            t1 = l2 + t0
            t3 = k0*m1 + k0*m2 + l2*l2*m2 + 2.0*l2*m2*t0
            t4 = 1.0/(m2*t1*t1 - t3)
            t5 = l1*m2*s2
            t6 = c1*l1
            t7 = c12*l2 + t6
            t8 = t7 - x1e
            t9 = l2*s12
            t10 = l1*s1 + t9
            t11 = be*(t10*y3 + t9*y4) - ke*t8
            t12 = wall*(t8 >= 0.0)
            t13 = Fa1 + t11*t12
            t14 = -Fa2*c12 + c12*g*m2 + s12*t13 + t5*y3*y3
            t15 = l2*t5*y4
            t16 = Fa2*t7 - g*(m1*t6 + m2*t7) + t15*y3 + t15*(y3 + y4)
            k2_1 = y3
            k2_2 = y4
            k2_3 = -t4*(t1*t14 - t10*(Fa1 + t11*t12) + t16)
            k2_4 = t4*(m2*t1*(-t10*t13 + t16) + t14*t3)/(l2*m2)
            y1 = q1 + half * k2_1
            y2 = q2 + half * k2_2
            y3 = qd1 + half * k2_3
            y4 = qd2 + half * k2_4
            c1 = cos(y1)
            s1 = sin(y1)
            c2 = cos(y2)
            s2 = sin(y2)
            c12 = cos(y1 + y2)
            s12 = sin(y1 + y2)
            t0 = c2*l1
            t1 = l2 + t0
            t3 = k0*m1 + k0*m2 + l2*l2*m2 + 2.0*l2*m2*t0
            t4 = 1.0/(m2*t1*t1 - t3)
            t5 = l1*m2*s2
            t6 = c1*l1
            t7 = c12*l2 + t6
            t8 = t7 - x1e
            t9 = l2*s12
            t10 = l1*s1 + t9
            t11 = be*(t10*y3 + t9*y4) - ke*t8
            t12 = wall*(t8 >= 0.0)
            t13 = Fa1 + t11*t12
            t14 = -Fa2*c12 + c12*g*m2 + s12*t13 + t5*y3*y3
            t15 = l2*t5*y4
            t16 = Fa2*t7 - g*(m1*t6 + m2*t7) + t15*y3 + t15*(y3 + y4)
            k3_1 = y3
            k3_2 = y4
            k3_3 = -t4*(t1*t14 - t10*(Fa1 + t11*t12) + t16)
            k3_4 = t4*(m2*t1*(-t10*t13 + t16) + t14*t3)/(l2*m2)
            y1 = q1 + step * k3_1
            y2 = q2 + step * k3_2
            y3 = qd1 + step * k3_3
            y4 = qd2 + step * k3_4
            c1 = cos(y1)
            s1 = sin(y1)
            c2 = cos(y2)
            s2 = sin(y2)
            c12 = cos(y1 + y2)
            s12 = sin(y1 + y2)
            t0 = c2*l1
            t1 = l2 + t0
            t3 = k0*m1 + k0*m2 + l2*l2*m2 + 2.0*l2*m2*t0
            t4 = 1.0/(m2*t1*t1 - t3)
            t5 = l1*m2*s2
            t6 = c1*l1
            t7 = c12*l2 + t6
            t8 = t7 - x1e
            t9 = l2*s12
            t10 = l1*s1 + t9
            t11 = be*(t10*y3 + t9*y4) - ke*t8
            t12 = wall*(t8 >= 0.0)
            t13 = Fa1 + t11*t12
            t14 = -Fa2*c12 + c12*g*m2 + s12*t13 + t5*y3*y3
            t15 = l2*t5*y4
            t16 = Fa2*t7 - g*(m1*t6 + m2*t7) + t15*y3 + t15*(y3 + y4)
            k4_1 = y3
            k4_2 = y4
            k4_3 = -t4*(t1*t14 - t10*(Fa1 + t11*t12) + t16)
            k4_4 = t4*(m2*t1*(-t10*t13 + t16) + t14*t3)/(l2*m2)
            q1 = q1 + sixth * (k1_1 + 2.0 * (k2_1 + k3_1) + k4_1)
            q2 = q2 + sixth * (k1_2 + 2.0 * (k2_2 + k3_2) + k4_2)
            qd1 = qd1 + sixth * (k1_3 + 2.0 * (k2_3 + k3_3) + k4_3)
            qd2 = qd2 + sixth * (k1_4 + 2.0 * (k2_4 + k3_4) + k4_4)
            det = det_scale * sin(q2)
            if any_true((fabs(det) < min_det) | (det * det0 <= 0.0)):
                return None
        return (q1, q2, qd1, qd2)

    return SimpleNamespace(position=position, jacobian=jacobian, jacobian_dot=jacobian_dot, det_jacobian=det_jacobian, mass_matrix=mass_matrix, coriolis_matrix=coriolis_matrix, gravity_vector=gravity_vector, wall_force=wall_force, outputs=outputs, derivatives=derivatives, contact_force=contact_force, dynamics=dynamics, advance=advance)


def regressor_functions(cos, sin, l1, l2, g):
    """The regressor of the dynamics in θ = (m1, m2), joint and Cartesian."""
    k0 = l2*l2

    def regressor(q1, q2, qd1, qd2, a1, a2, b1, b2):
        """Y(q, q̇, α, β) row-major, Y θ = M α + C β + G, θ = (m1, m2)."""
        c1 = cos(q1)
        c2 = cos(q2)
        s2 = sin(q2)
        c12 = cos(q1 + q2)
        t0 = a1*l1
        t1 = c1*g
        t2 = c12*g
        t4 = a2*l2
        t5 = c2*t0
        t6 = l1*s2
        t7 = b1*t6
        t8 = l2*qd2
        t9 = b2*t6
        return (l1*(t0 + t1), a1*k0 + a1*l1*l1 + a2*k0 + c2*l1*t4 + l1*t1 - l2*qd1*t9 + l2*t2 + 2.0*l2*t5 - t7*t8 - t8*t9, 0.0, l2*(a1*l2 + qd1*t7 + t2 + t4 + t5))

    def cartesian_regressor(q1, q2, qd1, qd2, ax1, ax2, r1, r2):
        """Φ row-major for a Cartesian a and r = ẋ − v: Φ θ = J⁻ᵀ(M α + C β + G), β = J⁻¹ r, α = J⁻¹(a − J̇ β); that is Φ θ = H a + Cx r + gx."""
        c1 = cos(q1)
        s1 = sin(q1)
        c2 = cos(q2)
        s2 = sin(q2)
        c12 = cos(q1 + q2)
        s12 = sin(q1 + q2)
        t0 = l1*s1
        t1 = l2*s12
        t2 = t0 + t1
        t3 = c1*l1
        t4 = c12*l2
        t5 = t3 + t4
        t6 = c12*t2 - s12*t5
        t7 = 1.0/t6
        t8 = -1.0/t6
        t9 = c12*r1 + r2*s12
        t10 = t8*t9
        t11 = qd1 + qd2
        t12 = r1*t5 + r2*t2
        t13 = -ax1 + c12*t11*t12*t8 - t10*(qd1*t3 + qd1*t4 + qd2*t4)
        t14 = -ax2 + s12*t11*t12*t8 - t10*(qd1*t0 + qd1*t1 + qd2*t1)
        t15 = t7*(c12*t13 + s12*t14)
        t16 = l1*t15
        t17 = l1*t7
        t18 = t17*(c1*g + t16)
        t19 = s2*t17
        t20 = t19*t9
        t21 = c2*t16
        t22 = t7*(t13*t5 + t14*t2)
        t23 = c12*g + l2*t15 - qd1*t20 + t21 - t22
        t24 = t12*t19
        t25 = -c2*l1*t22 + g*t3 + g*t4 + l1*l1*t15 + l2*l2*t15 + l2*qd2*t20 + 2.0*l2*t21 - l2*t22 - qd1*t24 - qd2*t24
        return (-c12*t18, -t7*(c12*t25 - t23*t5), -s12*t18, -t7*(s12*t25 - t2*t23))

    return SimpleNamespace(regressor=regressor, cartesian_regressor=cartesian_regressor)
