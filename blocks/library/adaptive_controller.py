"""The adaptive motion controller of Figure 1: Fa = Φ θ̂ − F, θ̂ updated by −Γ Φᵀ v."""

from __future__ import annotations

import math
from typing import Any

from blocks.engine.backend import SCALAR, Backend
from blocks.engine.block import KernelDefinedBlock, Port
from blocks.engine.emit import EmitContext, Emitted
from blocks.engine.members import Members, components, count_members, matrix_coefficients
from blocks.library.arm.generated import regressor_functions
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
class AdaptiveImpedanceController(KernelDefinedBlock):
    """The inner loop of the paper's adaptive impedance controller (eqs. 7, 8, 12, 13).

    a  = ẍ0 − Kv ė0 − Kp e0                          (m/s²)
    Fa = Φ(q, q̇, a, ẋ − v) θ̂ − F = Ĥ a + Ĉx (ẋ − v) + ĝx − F      (N)
    θ̂[k+1] = θ̂[k] − dt Γ Φᵀ v                       (forward Euler of θ̂̇ = −Γ Φᵀ v)

    Φ is the 2×2 regressor of the arm's Cartesian dynamics in θ = (m1, m2):
    Φ θ = J⁻ᵀ(M α + C β + G) with β = J⁻¹(ẋ − v) and α = J⁻¹(a − J̇ β), generated
    from the same symbolic model as ``two_link_arm`` (the kinematics l1, l2 and
    g are known; the masses are what θ̂ estimates). F is the force of the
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
        Sample period, s.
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
        super().__init__(
            inputs=INPUTS,
            outputs=[
                Port("Fa", 2, "N", "actuator force referred to the end effector"),
                Port("theta_hat", 2, "kg", "estimated parameters θ̂ = (m̂1, m̂2)"),
            ],
            feedthrough={"Fa": [p.name for p in INPUTS], "theta_hat": []},
            sample_time=dt,
        )

    @property
    def members(self) -> int | None:
        return count_members(self.Kp, self.Kv, self.Gamma, self.theta0)

    def regressor(self, backend: Backend = SCALAR):
        """The generated regressor functions with this controller's kinematics."""
        cos, sin = (math.cos, math.sin) if backend.members is None else (backend.cos, backend.sin)
        return regressor_functions(cos, sin, float(self.l1), float(self.l2), float(self.g))

    def initial_state(self) -> tuple:
        return self._theta0

    def kernels(self, backend: Backend):
        phi_of = self.regressor(backend).cartesian_regressor
        (p11, p12), (p21, p22) = self._gains[0]
        (v11, v12), (v21, v22) = self._gains[1]
        (g11, g12), (g21, g22) = self._gains[2]
        h = float(self.dt)
        scalar = backend.members is None
        memo: list = [None, None, None]  # inputs, state -> Φ: a pure cache, output then update

        def phi(state, inputs):
            if scalar and memo[0] == inputs and memo[1] == state:
                return memo[2]
            (xdd1, xdd2), (e1, e2), (ed1, ed2), (w1, w2), (q1, q2), (qd1, qd2), (xd1, xd2), _ = (
                inputs
            )
            a1 = xdd1 - v11 * ed1 - v12 * ed2 - p11 * e1 - p12 * e2
            a2 = xdd2 - v21 * ed1 - v22 * ed2 - p21 * e1 - p22 * e2
            result = phi_of(q1, q2, qd1, qd2, a1, a2, xd1 - w1, xd2 - w2)
            if scalar:
                memo[0], memo[1], memo[2] = inputs, state, result
            return result

        def output(t, state, inputs):
            P11, P12, P21, P22 = phi(state, inputs)
            th1, th2 = state
            F1, F2 = inputs[7]
            return ((P11 * th1 + P12 * th2 - F1, P21 * th1 + P22 * th2 - F2), state)

        def update(t, state, inputs):
            P11, P12, P21, P22 = phi(state, inputs)
            w1, w2 = inputs[3]
            r1 = P11 * w1 + P21 * w2  # (Φᵀ v)_1
            r2 = P12 * w1 + P22 * w2
            th1, th2 = state
            return (th1 - h * (g11 * r1 + g12 * r2), th2 - h * (g21 * r1 + g22 * r2))

        return output, update

    def emit(self, ctx: EmitContext) -> Emitted | None:
        """a, Φ, Fa and the θ̂ update inlined for the fused path; Φ is computed once per tick.

        The update reuses the Φ of the output stage: every input feeds Fa through,
        so all of them are final when the output runs.
        """
        if self.members is not None:
            return None
        phi_of = ctx.bind(self.regressor(SCALAR).cartesian_regressor, "phi")
        lit = ctx.literal
        (p11, p12), (p21, p22) = (map(lit, row) for row in self._gains[0])
        (v11, v12), (v21, v22) = (map(lit, row) for row in self._gains[1])
        (g11, g12), (g21, g22) = (map(lit, row) for row in self._gains[2])
        i = ctx.inputs
        xdd1, xdd2 = i["x0_ddot"]
        e1, e2 = i["e0"]
        ed1, ed2 = i["e0_dot"]
        w1, w2 = i["v"]
        (q1, q2), (qd1, qd2), (xd1, xd2), (F1, F2) = i["q"], i["qd"], i["x_dot"], i["F"]
        th1, th2 = ctx.state
        a1, a2, r1, r2 = (ctx.temporary(n) for n in ("a1", "a2", "r1", "r2"))
        P11, P12, P21, P22 = (ctx.temporary(n) for n in ("P11", "P12", "P21", "P22"))
        Fa, theta = ctx.outputs["Fa"], ctx.outputs["theta_hat"]
        h = lit(self.dt)
        return Emitted(
            output=[
                f"{a1} = {xdd1} - {v11} * {ed1} - {v12} * {ed2} - {p11} * {e1} - {p12} * {e2}",
                f"{a2} = {xdd2} - {v21} * {ed1} - {v22} * {ed2} - {p21} * {e1} - {p22} * {e2}",
                f"{P11}, {P12}, {P21}, {P22} = {phi_of}({q1}, {q2}, {qd1}, {qd2}, {a1}, {a2}, "
                f"{xd1} - {w1}, {xd2} - {w2})",
                f"{Fa[0]} = {P11} * {th1} + {P12} * {th2} - {F1}",
                f"{Fa[1]} = {P21} * {th1} + {P22} * {th2} - {F2}",
                f"{theta[0]}, {theta[1]} = {th1}, {th2}",
            ],
            update=[
                f"{r1} = {P11} * {w1} + {P21} * {w2}",
                f"{r2} = {P12} * {w1} + {P22} * {w2}",
                f"{ctx.new_state[0]} = {th1} - {h} * ({g11} * {r1} + {g12} * {r2})",
                f"{ctx.new_state[1]} = {th2} - {h} * ({g21} * {r1} + {g22} * {r2})",
            ],
        )


__all__ = ["AdaptiveImpedanceController"]
