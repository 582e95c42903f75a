"""The two-link arm of Figure 1 with its wall: its closed-form model and the block that runs it."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block, Port
from blocks.engine.members import Members, coefficient, components, count_members
from blocks.engine.solver.rows import rk4_sum
from blocks.errors import ParameterError, SingularConfigurationError
from blocks.library.registry import register

#: Default X(0) of the paper, m, used when neither X0 nor q0 is given.
PAPER_X0 = (0.5, 0.0)

Matrix = tuple[tuple[Any, Any], tuple[Any, Any]]  # 2×2, by rows


class Pose(NamedTuple):
    """The arm at joint angles q: the trig of q, x(q) (m) and J(q) = ∂x/∂q (m/rad)."""

    c1: Any
    s1: Any
    c2: Any
    s2: Any
    c12: Any
    s12: Any
    x: tuple[Any, Any]
    J: Matrix


class ArmModel(NamedTuple):
    """The closed form of docs/theory.md: link lengths l1, l2 (m), point masses m1, m2 (kg)
    at the links' distal ends, gravity g (m/s²) along −x2; q1 from the +x1 axis, q2
    relative to link 1 (rad).

    Each parameter a float or a members array; written with arithmetic and ops, so it
    runs on floats, member arrays and traced values alike. tests/figure1/test_model.py
    checks it against the Lagrangian derivation (sympy, a test dependency only).
    """

    l1: Any
    l2: Any
    m1: Any
    m2: Any
    g: Any

    def pose(self, q1: Any, q2: Any) -> Pose:
        """The trig of q, x (m) and J (m/rad): J11 = −x2, J21 = x1."""
        c1, s1, c12, s12 = ops.cos(q1), ops.sin(q1), ops.cos(q1 + q2), ops.sin(q1 + q2)
        x1, x2 = self.l1 * c1 + self.l2 * c12, self.l1 * s1 + self.l2 * s12
        J = ((-x2, -self.l2 * s12), (x1, self.l2 * c12))
        return Pose(c1, s1, ops.cos(q2), ops.sin(q2), c12, s12, (x1, x2), J)

    def jacobian_determinant(self, q2: Any) -> Any:
        """det J = l1 l2 sin q2 (m²): zero stretched out or folded."""
        return self.l1 * self.l2 * ops.sin(q2)

    def jacobian_rate(self, p: Pose, qd1: Any, qd2: Any) -> Matrix:
        """J̇ = Σ_k ∂J/∂q_k q̇_k (m/(rad·s))."""
        w = qd1 + qd2
        d12, d22 = -self.l2 * p.c12 * w, -self.l2 * p.s12 * w
        return ((d12 - self.l1 * p.c1 * qd1, d12), (d22 - self.l1 * p.s1 * qd1, d22))

    def mass_matrix(self, p: Pose) -> Matrix:
        """M(q) (kg·m²), symmetric positive definite."""
        M22 = self.m2 * self.l2 * self.l2
        a = self.m2 * self.l1 * self.l2 * p.c2
        M11 = (self.m1 + self.m2) * self.l1 * self.l1 + M22 + 2.0 * a
        return ((M11, M22 + a), (M22 + a, M22))

    def coriolis_matrix(self, p: Pose, qd1: Any, qd2: Any) -> Matrix:
        """C(q, q̇) (kg·m²/s) from the Christoffel symbols of M: Ṁ − 2C is skew-symmetric."""
        h = self.m2 * self.l1 * self.l2 * p.s2
        return ((-h * qd2, -h * (qd1 + qd2)), (h * qd1, 0.0))

    def gravity(self, p: Pose) -> tuple[Any, Any]:
        """G(q) = ∂U/∂q (N·m)."""
        u2 = self.m2 * self.l2 * p.c12
        return (self.g * ((self.m1 + self.m2) * self.l1 * p.c1 + u2), self.g * u2)

    def bias(self, p: Pose, qd1: Any, qd2: Any, b1: Any, b2: Any) -> tuple[Any, Any]:
        """C(q, q̇) b + G(q) (N·m), b in rad/s (C22 = 0)."""
        (C11, C12), (C21, _) = self.coriolis_matrix(p, qd1, qd2)
        G1, G2 = self.gravity(p)
        return (C11 * b1 + C12 * b2 + G1, C21 * b1 + G2)

    def joint_torque(self, p: Pose, qd: tuple, alpha: tuple, beta: tuple) -> tuple[Any, Any]:
        """M α + C β + G (N·m): linear in θ = (m1, m2), the regressor's Y(q, q̇, α, β) θ."""
        (M11, M12), (_, M22) = self.mass_matrix(p)
        B1, B2 = self.bias(p, *qd, *beta)
        return (M11 * alpha[0] + M12 * alpha[1] + B1, M12 * alpha[0] + M22 * alpha[1] + B2)

    def joint_acceleration(self, p: Pose, qd1: Any, qd2: Any, F1: Any, F2: Any) -> tuple:
        """q̈ (rad/s²) of M q̈ + C q̇ + G = Jᵀ F, F the total force on the end effector (N)."""
        (J11, J12), (J21, J22) = p.J
        (M11, M12), (_, M22) = M = self.mass_matrix(p)
        B1, B2 = self.bias(p, qd1, qd2, qd1, qd2)
        tau = (J11 * F1 + J21 * F2 - B1, J12 * F1 + J22 * F2 - B2)
        return solve2(M, M11 * M22 - M12 * M12, tau)


def solve2(A: Matrix, det: Any, b: tuple[Any, Any]) -> tuple[Any, Any]:
    """A⁻¹ b for a 2×2 matrix A of determinant ``det``, by its adjugate."""
    (a11, a12), (a21, a22) = A
    inverse = 1.0 / det
    return ((a22 * b[0] - a12 * b[1]) * inverse, (a11 * b[1] - a21 * b[0]) * inverse)


def cartesian_regressor(l1: Any, l2: Any, g: Any, q: tuple, qd: tuple, a: tuple, r: tuple):
    """Φ (rows) with Φ θ = H a + Cx r + gx, θ = (m1, m2), for the arm of links l1, l2.

    Column i is J⁻ᵀ (M α + C β + G) at θ = e_i, with β = J⁻¹ r and α = J⁻¹ (a − J̇ β)
    (docs/theory.md): a in m/s², r in m/s, Φ in N/kg.
    """
    units = (ArmModel(l1, l2, 1.0, 0.0, g), ArmModel(l1, l2, 0.0, 1.0, g))
    p = units[0].pose(*q)
    det = units[0].jacobian_determinant(q[1])
    beta = solve2(p.J, det, r)
    (d11, d12), (d21, d22) = units[0].jacobian_rate(p, *qd)
    a_joint = (a[0] - (d11 * beta[0] + d12 * beta[1]), a[1] - (d21 * beta[0] + d22 * beta[1]))
    alpha = solve2(p.J, det, a_joint)
    (J11, J12), (J21, J22) = p.J
    JT = ((J11, J21), (J12, J22))
    (P11, P21), (P12, P22) = (solve2(JT, det, u.joint_torque(p, qd, alpha, beta)) for u in units)
    return ((P11, P12), (P21, P22))


@register("two_link_arm")
class TwoLinkArm(Block):
    """A two-link arm in a vertical plane touching a wall at x1 = x1e.

    M(q) q̈ + C(q, q̇) q̇ + G(q) = Jᵀ(q) (Fa + F), with point masses m1, m2 at
    the distal ends of links l1, l2, gravity g along −x2, and the wall's force on
    the end effector F1 = −(be ẋ1 + ke (x1 − x1e)) while x1 ≥ x1e (else 0),
    F2 = 0, in the closed form of docs/theory.md (:class:`ArmModel`).

    Input ``Fa`` (N): the actuator force referred to the end effector, τ = Jᵀ Fa,
    held between hits. Outputs at each hit, from the state at that instant:
    ``q`` (rad), ``qd`` (rad/s), ``x`` end-effector position (m), ``x_dot`` its
    velocity (m/s), ``F`` the contact force on the end effector (N). No output
    depends directly on ``Fa``. Between hits the state [q, q̇] is advanced over
    ``dt`` by ``substeps`` classical RK4 steps with Fa held, the wall acting
    continuously (the arithmetic of the run's RK4 solver, operation for operation).

    With ``dt`` 0 (Simulink's sample time of a continuous block) the arm is a
    continuous block: the run's solver integrates [q, q̇], Fa is not held but
    read at every minor step, and the outputs are those of the state at each
    tick. The state is then (q1, q2, q̇1, q̇2, contact): four continuous
    components and a discrete mode, contact = 1 while the end effector touches
    the wall, initially x1(0) ≥ x1e. The surface x1 − x1e is a zero crossing:
    the solver locates the instants of touching (rising: contact = 1) and of
    leaving (falling: contact = 0), and between them the wall's force is
    contact · (−(be ẋ1 + ke (x1 − x1e))), smooth, so that no step of the solver
    straddles the switch. ``substeps`` is not used then.

    Parameters
    ----------
    l1, l2
        Link lengths, m.
    m1, m2
        Point masses at the elbow and at the end effector, kg.
    g
        Gravity, m/s², along −x2.
    x1e
        Wall position along x1, m.
    ke
        Wall stiffness, N/m.
    be
        Wall damping, N·s/m.
    wall
        Whether the wall is there (False: free motion only).
    X0
        Initial end-effector position, m; the joint angles follow by inverse
        kinematics with the elbow angle q2 in (0, π). Default [0.5, 0] (the
        paper's) when q0 is not given either.
    q0
        Initial joint angles, rad (instead of X0).
    qd0
        Initial joint velocities, rad/s.
    dt
        Sample period, s: outputs are taken and Fa is read every dt; 0 for the
        continuous arm (integrated by the run's solver, the wall's contact an event).
    substeps
        RK4 steps per sample period of a sampled arm. With the default, one
        sample's advance is within 1e-7 m of a tight scipy solve over Figure 1's
        scenario, and more substeps move the closed-loop run by less than 1e-6 m
        (tests/figure1).
    min_det
        Smallest admissible |det J| = l1 l2 |sin q2|, m²; below it the run stops
        with a SingularConfigurationError (the controller needs J⁻¹). So does a
        continuous arm whose det J has the other sign than at q(0) (it went straight
        through a singular configuration between two of the solver's stages), and a
        sampled arm whose det J changed sign within a substep.
    """

    fault_description = (
        "the arm reached a singular configuration (|det J| < min_det): stretched out or folded"
    )

    def __init__(
        self,
        l1: Any = 1.0,
        l2: Any = 1.0,
        m1: Any = 1.0,
        m2: Any = 1.0,
        g: Any = 9.81,
        x1e: Any = 0.65,
        ke: Any = 1000.0,
        be: Any = 10.0,
        wall: Any = True,
        X0: Any = None,
        q0: Any = None,
        qd0: Any = (0.0, 0.0),
        dt: float = 0.001,
        substeps: int = 2,
        min_det: float = 1e-3,
    ) -> None:
        self.l1, self.l2, self.m1, self.m2, self.g = l1, l2, m1, m2, g
        self.x1e, self.ke, self.be, self.wall = x1e, ke, be, wall
        self.X0, self.q0, self.qd0 = X0, q0, qd0
        self.dt, self.substeps, self.min_det = dt, substeps, min_det
        if not isinstance(substeps, int) or isinstance(substeps, bool) or substeps < 1:
            raise ParameterError(
                f"two_link_arm: substeps must be a positive integer, got {substeps!r}"
            )
        if not (float(min_det) >= 0.0):
            raise ParameterError(f"two_link_arm: min_det must be >= 0, got {min_det!r}")
        for name in ("l1", "l2", "m1", "m2"):
            if np.any(_values(getattr(self, name)) <= 0):
                raise ParameterError(f"two_link_arm: {name} must be positive")
        if X0 is not None and q0 is not None:
            raise ParameterError(
                "two_link_arm: give the initial position X0 or the angles q0, not both"
            )
        self._params = {
            name: coefficient(getattr(self, name))
            for name in ("l1", "l2", "m1", "m2", "g", "x1e", "ke", "be")
        }
        self._params["wall"] = coefficient(
            Members([float(bool(w)) for w in wall.values])
            if isinstance(wall, Members)
            else float(bool(wall))
        )
        #: The arm's closed form with this block's parameters.
        self.model = ArmModel(*(self._params[n] for n in ("l1", "l2", "m1", "m2", "g")))
        angles = (
            components(q0, 2)
            if q0 is not None
            else self._inverse_kinematics(PAPER_X0 if X0 is None else X0)
        )
        self._state0 = (*angles, *components(qd0, 2))
        #: Whether the run's solver integrates the arm (dt 0) rather than RK4 every dt.
        self.continuous_time: bool = float(dt) == 0.0
        wall_on = np.any(_values(self._params["wall"]) != 0.0)
        if self.continuous_time:
            x1 = _values(self.model.pose(*angles).x[0])
            touching = (x1 >= _values(self._params["x1e"])) & (_values(self._params["wall"]) != 0)
            self._state0 = (*self._state0, _component(touching.astype(float)))
        det = _values(self.model.jacobian_determinant(angles[1]))
        #: The sign of det J at q(0) (per member): the side of the singular configurations
        #: the arm starts on, which it may not leave (:meth:`derivatives`).
        self._det_side = _component(np.sign(det))
        if np.any(np.abs(det) < float(min_det)):
            raise ParameterError(
                f"two_link_arm: the initial configuration q = {angles} is singular "
                f"(|det J| = {np.min(np.abs(det)):.3g} m² < min_det = {min_det})"
            )
        super().__init__(
            inputs=[Port("Fa", 2, "N", "actuator force referred to the end effector")],
            outputs=[
                Port("q", 2, "rad", "joint angles"),
                Port("qd", 2, "rad/s", "joint velocities"),
                Port("x", 2, "m", "end-effector position"),
                Port("x_dot", 2, "m/s", "end-effector velocity"),
                Port("F", 2, "N", "contact force of the wall on the end effector"),
            ],
            feedthrough=False,
            sample_time=None if self.continuous_time else dt,
            continuous_states=4 if self.continuous_time else 0,
            zero_crossings=1 if self.continuous_time and wall_on else 0,
        )

    @property
    def members(self) -> int | None:
        return count_members(
            *(
                getattr(self, n)
                for n in ("l1", "l2", "m1", "m2", "g", "x1e", "ke", "be", "wall", "X0", "q0", "qd0")
            )
        )

    def _inverse_kinematics(self, X0: Any) -> tuple[Any, Any]:
        """q with x(q) = X0 and q2 in (0, π) (for X0 = [0.5, 0] the elbow is below the x1 axis)."""
        x1, x2 = (np.asarray(c, dtype=float) for c in components(X0, 2))
        l1, l2 = (np.asarray(self._params[n]) for n in ("l1", "l2"))
        cos_q2 = (x1 * x1 + x2 * x2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if np.any(np.abs(cos_q2) >= 1.0):
            raise ParameterError(
                f"two_link_arm: X0 = {X0} is out of reach of the arm, or on its boundary "
                "(a singular configuration)"
            )
        q2 = np.arccos(cos_q2)
        q1 = np.arctan2(x2, x1) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        return _component(q1), _component(q2)

    def initial_state(self) -> tuple:
        return self._state0

    def _wall_force(self, x1: Any, x1_dot: Any) -> Any:
        """F1 while touching (N): −(be ẋ1 + ke (x1 − x1e)), times ``wall`` (1 on, 0 off)."""
        p = self._params
        return -p["wall"] * (p["be"] * x1_dot + p["ke"] * (x1 - p["x1e"]))

    def _motion(self, q1: Any, q2: Any, qd1: Any, qd2: Any) -> tuple[Pose, tuple, tuple]:
        """The pose at q, x (m) and ẋ = J q̇ (m/s)."""
        p = self.model.pose(q1, q2)
        (J11, J12), (J21, J22) = p.J
        return p, p.x, (J11 * qd1 + J12 * qd2, J21 * qd1 + J22 * qd2)

    def _sampled_force(self, x: tuple, x_dot: tuple) -> Any:
        """F1 of the sampled arm (N): the wall's force where x1 ≥ x1e, else 0."""
        return ops.where(x[0] >= self._params["x1e"], self._wall_force(x[0], x_dot[0]), 0.0)

    def output(self, t, state, inputs):
        q1, q2, qd1, qd2 = state[:4]
        _, x, x_dot = self._motion(q1, q2, qd1, qd2)
        if self.continuous_time:
            F1 = state[4] * self._wall_force(x[0], x_dot[0])  # state[4]: the contact mode
        else:
            F1 = self._sampled_force(x, x_dot)
        return ((q1, q2), (qd1, qd2), x, x_dot, (F1, 0.0))

    def derivatives(self, t, state, inputs):
        """(q̇1, q̇2, q̈1, q̈2) of M q̈ + C q̇ + G = Jᵀ(Fa + F), F from the contact mode."""
        q1, q2, qd1, qd2, contact = state
        det = self.model.jacobian_determinant(q2)
        # Below min_det on the side the arm started on, or on the other side: a long solver
        # step may pass straight through a singular configuration between two stages.
        limit = float(self.min_det)
        low = self._det_side * det < limit if limit > 0.0 else ops.fabs(det) < limit
        if ops.any_true(low):
            raise SingularConfigurationError(
                f"the arm reached a singular configuration (|det J| < {float(self.min_det)} m²) "
                f"at t = {_show(t)} s, at q = ({_show(q1)}, {_show(q2)}) rad; the arm is "
                "stretched out or folded"
            )
        Fa1, Fa2 = inputs[0]
        p, x, x_dot = self._motion(q1, q2, qd1, qd2)
        F1 = contact * self._wall_force(x[0], x_dot[0])
        return (qd1, qd2, *self.model.joint_acceleration(p, qd1, qd2, Fa1 + F1, Fa2))

    def zero_crossings(self, t, state, inputs):
        """x1 − x1e, m: zero where the end effector touches or leaves the wall (no wall: none)."""
        if not self.zero_crossing_count:
            return ()
        return (self.model.pose(state[0], state[1]).x[0] - self._params["x1e"],)

    def on_crossing(self, t, state, inputs, crossed):
        """contact = 1 where x1 − x1e rose through 0 (touching), 0 where it fell (leaving)."""
        q1, q2, qd1, qd2, contact = state
        flag = crossed[0]
        contact = ops.where(flag > 0.0, 1.0, ops.where(flag < 0.0, 0.0, contact))
        return (q1, q2, qd1, qd2, contact)

    def _sampled_rates(self, y: tuple, Fa1: Any, Fa2: Any) -> tuple:
        """(q̇, q̈) of the sampled arm with Fa held, the wall acting at the state y itself."""
        q1, q2, qd1, qd2 = y
        p, x, x_dot = self._motion(q1, q2, qd1, qd2)
        F1 = self._sampled_force(x, x_dot)
        return (qd1, qd2, *self.model.joint_acceleration(p, qd1, qd2, Fa1 + F1, Fa2))

    def update(self, t, state, inputs):
        """The state dt later: ``substeps`` classical RK4 steps with Fa held.

        Stops with a SingularConfigurationError where |det J| fell below ``min_det``
        after some substep, or changed sign (the arm passed through a singular
        configuration within one).
        """
        if self.continuous_time:  # the solver integrates; the mode changes at events
            return state
        Fa1, Fa2 = inputs[0]
        step = float(self.dt) / self.substeps
        half = 0.5 * step
        det0 = self.model.jacobian_determinant(state[1])
        y = state
        for _ in range(self.substeps):
            k1 = self._sampled_rates(y, Fa1, Fa2)
            k2 = self._sampled_rates(_stage(y, half, k1), Fa1, Fa2)
            k3 = self._sampled_rates(_stage(y, half, k2), Fa1, Fa2)
            k4 = self._sampled_rates(_stage(y, step, k3), Fa1, Fa2)
            y = tuple(rk4_sum(*c) for c in zip(y, (step,) * 4, k1, k2, k3, k4, strict=True))
            det = self.model.jacobian_determinant(y[1])
            if ops.any_true((ops.fabs(det) < float(self.min_det)) | (det * det0 <= 0.0)):
                self._singular(t, state[0], state[1], Fa1, Fa2)
        return y

    def _singular(self, t: float, q1: Any, q2: Any, Fa1: Any, Fa2: Any) -> None:
        """Raise the error of an advance that met a singular configuration."""
        h, min_det = float(self.dt), float(self.min_det)
        raise SingularConfigurationError(
            f"the arm reached a singular configuration (|det J| < {min_det} m²) "
            f"between t = {t:.6g} s and t = {t + h:.6g} s, starting from "
            f"q = ({_show(q1)}, {_show(q2)}) rad with Fa = "
            f"({_show(Fa1)}, {_show(Fa2)}) N; the arm is stretched out or folded"
        )


def _stage(y: tuple, h: float, k: tuple) -> tuple:
    """y + h k, component by component: an RK4 stage's state."""
    return tuple(yi + h * ki for yi, ki in zip(y, k, strict=True))


def _values(value: Any) -> np.ndarray:
    return np.asarray(value.values if isinstance(value, Members) else value, dtype=float)


def _component(value: np.ndarray) -> Any:
    return float(value) if np.ndim(value) == 0 else np.ascontiguousarray(value)


def _show(value: Any) -> str:
    return (
        f"{value:.4g}"
        if isinstance(value, float)
        else np.array2string(np.asarray(value), precision=4)
    )


__all__ = ["PAPER_X0", "ArmModel", "Pose", "TwoLinkArm", "cartesian_regressor", "solve2"]
