"""The two-link arm of Figure 1 with its wall, as one physical block."""

from __future__ import annotations

from functools import cached_property
from types import SimpleNamespace
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block, Port
from blocks.engine.members import Members, coefficient, components, count_members
from blocks.errors import ParameterError, SingularConfigurationError
from blocks.library.arm.generated import plant_functions
from blocks.library.registry import register

#: Default X(0) of the paper, m, used when neither X0 nor q0 is given.
PAPER_X0 = (0.5, 0.0)


@register("two_link_arm")
class TwoLinkArm(Block):
    """A two-link arm in a vertical plane touching a wall at x1 = x1e.

    M(q) q̈ + C(q, q̇) q̇ + G(q) = Jᵀ(q) (Fa + F), with point masses m1, m2 at
    the distal ends of links l1, l2, gravity g along −x2, and the wall's force on
    the end effector F1 = −(be ẋ1 + ke (x1 − x1e)) while x1 ≥ x1e (else 0),
    F2 = 0. The equations are generated from :mod:`blocks.library.arm.symbolic`.

    Input ``Fa`` (N): the actuator force referred to the end effector, τ = Jᵀ Fa,
    held between hits. Outputs at each hit, from the state at that instant:
    ``q`` (rad), ``qd`` (rad/s), ``x`` end-effector position (m), ``x_dot`` its
    velocity (m/s), ``F`` the contact force on the end effector (N). No output
    depends directly on ``Fa``. Between hits the state [q, q̇] is advanced over
    ``dt`` by ``substeps`` classical RK4 steps with Fa held, the wall acting
    continuously (the same integration as ``arm_advance`` of the C model).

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
        with a SingularConfigurationError (the controller needs J⁻¹).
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
            x1 = _values(self._model.position(*angles)[0])
            touching = (x1 >= _values(self._params["x1e"])) & (_values(self._params["wall"]) != 0)
            self._state0 = (*self._state0, _component(touching.astype(float)))
        det = _values(self._params["l1"] * self._params["l2"] * np.sin(np.asarray(angles[1])))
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

    def functions(self) -> SimpleNamespace:
        """The generated kinematics and dynamics with this block's parameters.

        Written with :mod:`blocks.engine.ops`, so they compute on floats, members
        arrays and traced values alike.
        """
        return plant_functions(ops.cos, ops.sin, ops.fabs, ops.any_true, **self._params)

    @cached_property
    def _model(self) -> SimpleNamespace:
        return self.functions()

    def initial_state(self) -> tuple:
        return self._state0

    def output(self, t, state, inputs):
        if self.continuous_time:
            x1, x2, v1, v2, F1, F2 = self._contact_outputs(state)
            q1, q2, qd1, qd2 = state[:4]
        else:
            q1, q2, qd1, qd2 = state
            x1, x2, v1, v2, F1, F2 = self._model.outputs(q1, q2, qd1, qd2)
        return ((q1, q2), (qd1, qd2), (x1, x2), (v1, v2), (F1, F2))

    def _contact_outputs(self, state: tuple) -> tuple:
        """(x1, x2, ẋ1, ẋ2, F1, F2) of the continuous arm: the wall's force from the mode."""
        q1, q2, qd1, qd2, contact = state
        x1, x2, v1, v2, _, _ = self._model.outputs(q1, q2, qd1, qd2)
        F1, F2 = self._model.contact_force(x1, v1)
        return (x1, x2, v1, v2, contact * F1, contact * F2)

    def derivatives(self, t, state, inputs):
        """(q̇1, q̇2, q̈1, q̈2) of M q̈ + C q̇ + G = Jᵀ(Fa + F), F from the contact mode."""
        q1, q2, qd1, qd2, _ = state
        (det,) = self._model.det_jacobian(q1, q2)
        if ops.any_true(ops.fabs(det) < float(self.min_det)):
            raise SingularConfigurationError(
                f"the arm reached a singular configuration (|det J| < {float(self.min_det)} m²) "
                f"at t = {_show(t)} s, at q = ({_show(q1)}, {_show(q2)}) rad; the arm is "
                "stretched out or folded"
            )
        Fa1, Fa2 = inputs[0]
        _, _, _, _, F1, F2 = self._contact_outputs(state)
        return self._model.dynamics(q1, q2, qd1, qd2, Fa1 + F1, Fa2 + F2)

    def zero_crossings(self, t, state, inputs):
        """x1 − x1e, m: zero where the end effector touches or leaves the wall (no wall: none)."""
        if not self.zero_crossing_count:
            return ()
        q1, q2 = state[0], state[1]
        return (self._model.position(q1, q2)[0] - self._params["x1e"],)

    def on_crossing(self, t, state, inputs, crossed):
        """contact = 1 where x1 − x1e rose through 0 (touching), 0 where it fell (leaving)."""
        q1, q2, qd1, qd2, contact = state
        flag = crossed[0]
        contact = ops.where(flag > 0.0, 1.0, ops.where(flag < 0.0, 0.0, contact))
        return (q1, q2, qd1, qd2, contact)

    def update(self, t, state, inputs):
        if self.continuous_time:  # the solver integrates; the mode changes at events
            return state
        Fa1, Fa2 = inputs[0]
        new = self._model.advance(
            *state, Fa1, Fa2, float(self.dt), self.substeps, float(self.min_det)
        )
        if new is None:
            self._singular(t, state[0], state[1], Fa1, Fa2)
        return new

    def _singular(self, t: float, q1: Any, q2: Any, Fa1: Any, Fa2: Any) -> None:
        """Raise the error of an advance that met a singular configuration."""
        h, min_det = float(self.dt), float(self.min_det)
        raise SingularConfigurationError(
            f"the arm reached a singular configuration (|det J| < {min_det} m²) "
            f"between t = {t:.6g} s and t = {t + h:.6g} s, starting from "
            f"q = ({_show(q1)}, {_show(q2)}) rad with Fa = "
            f"({_show(Fa1)}, {_show(Fa2)}) N; the arm is stretched out or folded"
        )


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


__all__ = ["PAPER_X0", "TwoLinkArm"]
