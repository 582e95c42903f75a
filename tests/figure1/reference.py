"""An independent continuous-time solve of Figure 1's closed loop (numpy + scipy solve_ivp).

Written from model.md by hand, without the block library or the generated
model: the arm in joint space, the controller in the Cartesian form of the
paper (H, Cx, gx through J⁻¹), the filters as differential equations, the
update law as an ODE. The wall's damping term switches on at x1 = x1e, so the
solve stops at every crossing (an event) and restarts there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from tests.figure1.build import SCENARIO


@dataclass
class Reference:
    """The continuous solution as dense pieces between wall crossings."""

    pieces: list  # (t_start, t_end, OdeSolution)
    params: dict

    def state(self, t: np.ndarray) -> np.ndarray:
        """States (T, 12) at the times ``t``: q, qd, xa, xa_dot, w, theta_hat."""
        t = np.asarray(t, dtype=float)
        out = np.empty((t.size, 12))
        for i, (lo, hi, sol) in enumerate(self.pieces):
            last = i == len(self.pieces) - 1
            sel = (t >= lo) & ((t <= hi) if last else (t < hi))
            if np.any(sel):
                out[sel] = sol(t[sel]).T
        return out

    def position(self, t: np.ndarray) -> np.ndarray:
        """End-effector position (T, 2), m."""
        return np.array([forward_kinematics(q, self.params) for q in self.state(t)[:, 0:2]])


def forward_kinematics(q: np.ndarray, p: dict) -> np.ndarray:
    l1, l2 = p["l1"], p["l2"]
    return np.array(
        [l1 * np.cos(q[0]) + l2 * np.cos(q[0] + q[1]), l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1])]
    )


def jacobian(q: np.ndarray, p: dict) -> np.ndarray:
    l1, l2 = p["l1"], p["l2"]
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def jacobian_rate(q: np.ndarray, qd: np.ndarray, p: dict) -> np.ndarray:
    l1, l2 = p["l1"], p["l2"]
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    w12 = qd[0] + qd[1]
    return np.array(
        [
            [-l1 * c1 * qd[0] - l2 * c12 * w12, -l2 * c12 * w12],
            [-l1 * s1 * qd[0] - l2 * s12 * w12, -l2 * s12 * w12],
        ]
    )


def joint_model(q: np.ndarray, qd: np.ndarray, m1: float, m2: float, p: dict):
    """M, C (Christoffel form) and G of model.md, typed in from the page."""
    l1, l2, g = p["l1"], p["l2"], p["g"]
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    M11 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2
    M12 = m2 * l2**2 + m2 * l1 * l2 * c2
    M = np.array([[M11, M12], [M12, m2 * l2**2]])
    h = m2 * l1 * l2 * s2
    C = np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
    G = np.array([(m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12, m2 * g * l2 * c12])
    return M, C, G


def cartesian_model(q: np.ndarray, qd: np.ndarray, m1: float, m2: float, p: dict):
    """H, Cx, gx of the paper's eq. (1): H = J⁻ᵀ M J⁻¹, Cx = J⁻ᵀ(C − M J⁻¹ J̇)J⁻¹, gx = J⁻ᵀ G."""
    M, C, G = joint_model(q, qd, m1, m2, p)
    Ji = np.linalg.inv(jacobian(q, p))
    JiT = Ji.T
    H = JiT @ M @ Ji
    Cx = JiT @ (C - M @ Ji @ jacobian_rate(q, qd, p)) @ Ji
    return H, Cx, JiT @ G


def wall_force(x: np.ndarray, xdot: np.ndarray, p: dict) -> np.ndarray:
    if p.get("wall", True) and x[0] >= p["x1e"]:
        return np.array([-(p["be"] * xdot[0] + p["ke"] * (x[0] - p["x1e"])), 0.0])
    return np.zeros(2)


def desired(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scenario's xd(t) and its first two derivatives, differentiated by hand."""
    w1, w2 = np.pi / 10, np.pi / 5
    xd = np.array([0.5 + 0.15 * (1 - np.cos(w1 * t)), 0.1 * np.sin(w2 * t)])
    xd_dot = np.array([0.15 * w1 * np.sin(w1 * t), 0.1 * w2 * np.cos(w2 * t)])
    xd_ddot = np.array([0.15 * w1**2 * np.cos(w1 * t), -0.1 * w2**2 * np.sin(w2 * t)])
    return xd, xd_dot, xd_ddot


def signals(t: float, s: np.ndarray, p: dict) -> dict[str, np.ndarray]:
    """Every signal of the loop at one state (for the right-hand side and for V)."""
    q, qd, xa, xa_dot, w, th = s[0:2], s[2:4], s[4:6], s[6:8], s[8:10], s[10:12]
    I2 = np.eye(2)
    Mi, Bi, Ki = p["M"] * I2, p["B"] * I2, p["K"] * I2
    Kp, Kv, lam = p["Kp"] * I2, p["Kv"] * I2, p["lam"]
    J = jacobian(q, p)
    x, xdot = forward_kinematics(q, p), J @ qd
    F = wall_force(x, xdot, p)
    sign = -1.0 if p.get("force_sign") == "literal" else 1.0
    F_err = sign * (F - np.asarray(p["Fd"]))
    xa_ddot = np.linalg.solve(Mi, F_err - Bi @ xa_dot - Ki @ xa)
    xd, xd_dot, xd_ddot = desired(t)
    x0, x0_dot, x0_ddot = xd + xa, xd_dot + xa_dot, xd_ddot + xa_ddot
    e0, e0_dot = x - x0, xdot - x0_dot
    v = e0_dot + w
    a = x0_ddot - Kv @ e0_dot - Kp @ e0
    Phi = np.column_stack(
        [
            H @ a + Cx @ (xdot - v) + gx
            for H, Cx, gx in (cartesian_model(q, qd, *unit, p) for unit in ((1, 0), (0, 1)))
        ]
    )
    Fa = Phi @ th - F
    M, C, G = joint_model(q, qd, p["m1"], p["m2"], p)
    qdd = np.linalg.solve(M, J.T @ (Fa + F) - C @ qd - G)
    return {
        "x": x, "xdot": xdot, "F": F, "xa_ddot": xa_ddot, "v": v, "e0": e0, "e0_dot": e0_dot,
        "qdd": qdd, "w_dot": -lam * w + Kp @ e0 + (Kv - lam * I2) @ e0_dot,
        "theta_dot": -p["Gamma"] * Phi.T @ v,
    }  # fmt: skip


def rhs(t: float, s: np.ndarray, p: dict) -> np.ndarray:
    sig = signals(t, s, p)
    return np.concatenate(
        [s[2:4], sig["qdd"], s[6:8], sig["xa_ddot"], sig["w_dot"], sig["theta_dot"]]
    )


def initial_state(p: dict) -> np.ndarray:
    x1, x2 = p["X0"]
    l1, l2 = p["l1"], p["l2"]
    q2 = np.arccos((x1**2 + x2**2 - l1**2 - l2**2) / (2 * l1 * l2))
    q1 = np.arctan2(x2, x1) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.concatenate([[q1, q2], np.zeros(8), np.asarray(p["theta0"], dtype=float)])


def solve(duration: float | None = None, rtol: float = 1e-10, atol: float = 1e-12, **overrides):
    """Solve the closed loop from 0 to ``duration``; restart at every wall crossing."""
    p = {**SCENARIO, **overrides}
    end = p["duration"] if duration is None else duration

    def crossing(t, s, p):
        return forward_kinematics(s[0:2], p)[0] - p["x1e"]

    crossing.terminal = True
    pieces = []
    t0, s0 = 0.0, initial_state(p)
    while True:
        sol = solve_ivp(rhs, (t0, end), s0, method="DOP853", rtol=rtol, atol=atol,
                        args=(p,), events=crossing, dense_output=True)  # fmt: skip
        if sol.status == -1:
            raise RuntimeError(sol.message)
        pieces.append((t0, sol.t[-1], sol.sol))
        if sol.status == 0:
            return Reference(pieces, p)
        # restart just past the crossing, so that the event does not fire again at once
        t0 = sol.t[-1] + 1e-12
        s0 = sol.sol(t0)


def arm_rhs(t: float, s: np.ndarray, Fa: np.ndarray, p: dict) -> np.ndarray:
    """The arm alone with Fa held: M q̈ + C q̇ + G = Jᵀ(Fa + F)."""
    q, qd = s[0:2], s[2:4]
    J = jacobian(q, p)
    F = wall_force(forward_kinematics(q, p), J @ qd, p)
    M, C, G = joint_model(q, qd, p["m1"], p["m2"], p)
    return np.concatenate([qd, np.linalg.solve(M, J.T @ (Fa + F) - C @ qd - G)])


def arm_steps(states: np.ndarray, forces: np.ndarray, dt: float, **overrides) -> np.ndarray:
    """From each state (row of q, qd) the state dt later with that row's Fa held (tight solve)."""
    p = {**SCENARIO, **overrides}
    out = np.empty_like(states)
    for i, (s0, Fa) in enumerate(zip(states, forces, strict=True)):
        sol = solve_ivp(arm_rhs, (0.0, dt), s0, method="DOP853", rtol=1e-12, atol=1e-13,
                        args=(Fa, p))  # fmt: skip
        out[i] = sol.y[:, -1]
    return out
