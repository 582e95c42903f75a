"""The adaptive motion controller of Figure 1: Fa = Φ θ̂ − F, θ̂ updated by −Γ Φᵀ v."""

from __future__ import annotations

from typing import Any

from blocks.engine.block import Block, Port
from blocks.engine.members import Members, components, count_members, matrix_coefficients
from blocks.library.arm.two_link_arm import cartesian_regressor
from blocks.library.impedance_filter import positive_definite
from blocks.library.registry import register

INPUTS = (
    Port("x0_ddot", 2, "m/s²", "modified reference acceleration ẍ0 = ẍd + ẍa"),
    Port("e0", 2, "m", "tracking error of the modified reference, e0 = x − x0"),
    Port("e0_dot", 2, "m/s", "its rate, ė0 = ẋ − ẋ0"),
    Port("v", 2, "m/s", "the λ-filtered error"),
    Port("q", 2, "rad", "joint angles"),
    Port("qd", 2, "rad/s", "joint velocities"),
    Port("x_dot", 2, "m/s", "end-effector velocity"),
    Port("F", 2, "N", "measured contact force on the end effector"),
)


@register("adaptive_impedance_controller")
class AdaptiveImpedanceController(Block):
    """The inner loop of the paper's adaptive impedance controller (eqs. 7, 8, 12, 13).

    a  = ẍ0 − Kv ė0 − Kp e0                          (m/s²)
    Fa = Φ(q, q̇, a, ẋ − v) θ̂ − F = Ĥ a + Ĉx (ẋ − v) + ĝx − F      (N)
    θ̂[k+1] = θ̂[k] − dt Γ Φᵀ v                       (forward Euler of θ̂̇ = −Γ Φᵀ v)

    With ``dt`` 0 (Simulink's sample time of a continuous block) the update law is
    not sampled: θ̂ is a continuous state and the run's solver integrates
    θ̂̇ = −Γ Φᵀ v itself; Fa and the feedthrough are the same.

    Φ is the 2×2 regressor of the arm's Cartesian dynamics in θ = (m1, m2):
    Φ θ = J⁻ᵀ(M α + C β + G) with β = J⁻¹(ẋ − v) and α = J⁻¹(a − J̇ β), from the
    closed form of ``two_link_arm`` (the kinematics l1, l2 and g are known; the
    masses are what θ̂ estimates). F is the force of the
    environment on the end effector. Outputs ``Fa`` (N, depends directly on
    every input) and ``theta_hat`` (kg, the estimate held since the last hit,
    depends on no input).

    Parameters
    ----------
    Kp
        Position gain, 1/s²: a scalar (Kp·I) or a 2×2 symmetric positive definite matrix
        (the three gains and theta0 may be ``Members``, one value per member).
    Kv
        Velocity gain, 1/s: scalar or 2×2 symmetric positive definite matrix.
    Gamma
        Adaptation gain Γ, kg·s²/m² (θ̂̇ in kg/s from Φᵀv in m²/s³): a scalar
        (Γ·I) or a 2×2 symmetric positive definite matrix.
    l1, l2
        Link lengths the controller assumes, m.
    g
        Gravity the controller assumes, m/s².
    theta0
        Initial estimate θ̂(0) = (m̂1, m̂2), kg.
    dt
        Sample period, s; 0: continuous (θ̂ integrated by the run's solver).
    """

    def __init__(
        self,
        Kp: Any = 30.0,
        Kv: Any = 15.0,
        Gamma: Any = 0.5,
        l1: float = 1.0,
        l2: float = 1.0,
        g: float = 9.81,
        theta0: Any = (0.0, 0.0),
        dt: float = 0.001,
    ) -> None:
        self.Kp, self.Kv, self.Gamma = Kp, Kv, Gamma
        self.l1, self.l2, self.g, self.theta0, self.dt = l1, l2, g, theta0, dt
        for name in ("Kp", "Kv", "Gamma"):
            value = getattr(self, name)
            for one in value.values if isinstance(value, Members) else [value]:
                positive_definite(one, 2, name, "adaptive_impedance_controller")
        self._gains = [matrix_coefficients(getattr(self, n), 2, 2) for n in ("Kp", "Kv", "Gamma")]
        self._theta0 = components(theta0, 2)
        #: Whether θ̂ is a continuous state (dt 0) rather than updated every dt.
        self.continuous_time: bool = float(dt) == 0.0
        super().__init__(
            inputs=INPUTS,
            outputs=[
                Port("Fa", 2, "N", "actuator force referred to the end effector"),
                Port("theta_hat", 2, "kg", "estimated parameters θ̂ = (m̂1, m̂2)"),
            ],
            feedthrough={"Fa": [p.name for p in INPUTS], "theta_hat": []},
            sample_time=None if self.continuous_time else dt,
            continuous_states=2 if self.continuous_time else 0,
        )

    @property
    def members(self) -> int | None:
        return count_members(self.Kp, self.Kv, self.Gamma, self.theta0)

    def initial_state(self) -> tuple:
        return self._theta0

    def _phi(self, inputs):
        """Φ(q, q̇, a, ẋ − v) row-major, with a = ẍ0 − Kv ė0 − Kp e0."""
        (p11, p12), (p21, p22) = self._gains[0]
        (v11, v12), (v21, v22) = self._gains[1]
        (xdd1, xdd2), (e1, e2), (ed1, ed2), (w1, w2), (q1, q2), (qd1, qd2), (xd1, xd2), _ = inputs
        a1 = xdd1 - v11 * ed1 - v12 * ed2 - p11 * e1 - p12 * e2
        a2 = xdd2 - v21 * ed1 - v22 * ed2 - p21 * e1 - p22 * e2
        l1, l2, g = float(self.l1), float(self.l2), float(self.g)
        r = (xd1 - w1, xd2 - w2)
        (P11, P12), (P21, P22) = cartesian_regressor(l1, l2, g, (q1, q2), (qd1, qd2), (a1, a2), r)
        return P11, P12, P21, P22

    def output(self, t, state, inputs):
        P11, P12, P21, P22 = self._phi(inputs)
        th1, th2 = state
        F1, F2 = inputs[7]
        return ((P11 * th1 + P12 * th2 - F1, P21 * th1 + P22 * th2 - F2), state)

    def update(self, t, state, inputs):
        if self.continuous_time:  # the solver integrates θ̂ between ticks
            return state
        rate1, rate2 = self.derivatives(t, state, inputs)
        th1, th2 = state
        h = float(self.dt)
        return (th1 + h * rate1, th2 + h * rate2)

    def derivatives(self, t, state, inputs):
        """The update law θ̂̇ = −Γ Φᵀ v (kg/s); the discrete update is its forward Euler step."""
        P11, P12, P21, P22 = self._phi(inputs)
        (g11, g12), (g21, g22) = self._gains[2]
        w1, w2 = inputs[3]
        r1 = P11 * w1 + P21 * w2  # (Φᵀ v)_1
        r2 = P12 * w1 + P22 * w2
        return (-(g11 * r1 + g12 * r2), -(g21 * r1 + g22 * r2))


__all__ = ["AdaptiveImpedanceController"]
