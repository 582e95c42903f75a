"""Figure 1 built in Python, block by block: the reference the YAML file is checked against."""

from __future__ import annotations

from typing import Any

from blocks.engine.diagram import Diagram
from blocks.library import (
    AdaptiveImpedanceController,
    Constant,
    ImpedanceFilter,
    LambdaFilter,
    Sum,
    Trajectory,
    TwoLinkArm,
)

#: The default scenario of model.md.
SCENARIO: dict[str, Any] = {
    "M": 1.0, "B": 10.0, "K": 25.0,
    "Kp": 30.0, "Kv": 15.0, "Gamma": 0.5, "lam": 15.0,
    "m1": 1.0, "m2": 1.0, "l1": 1.0, "l2": 1.0, "g": 9.81,
    "x1e": 0.65, "ke": 1000.0, "be": 10.0,
    "X0": (0.5, 0.0), "theta0": (0.0, 0.0), "Fd": (0.0, 0.0),
    "xd": ("0.5 + 0.15*(1 - cos(pi*t/10))", "0.1*sin(pi*t/5)"),
    "dt": 0.001, "duration": 10.0,
}  # fmt: skip

RECORDED = (
    "trajectory.xd",
    "trajectory.xd_dot",
    "arm.x",
    "arm.x_dot",
    "arm.q",
    "arm.qd",
    "arm.F",
    "impedance.xa",
    "impedance.xa_dot",
    "lambda_filter.v",
    "controller.Fa",
    "controller.theta_hat",
    "xi.y",
    "xi_dot.y",
)


def figure1(**overrides: Any) -> Diagram:
    """The diagram of the paper's Figure 1 with the default scenario, or with ``overrides``."""
    p = {**SCENARIO, **overrides}
    dt = p["dt"]
    d = Diagram("figure1", "adaptive impedance controller of a two-link arm touching a wall")
    d.add("trajectory", Trajectory(xd=list(p["xd"])))
    d.add("arm", TwoLinkArm(l1=p["l1"], l2=p["l2"], m1=p["m1"], m2=p["m2"], g=p["g"],
                            x1e=p["x1e"], ke=p["ke"], be=p["be"], wall=p.get("wall", True),
                            X0=p["X0"], dt=dt, **({"substeps": p["substeps"]}
                                                  if "substeps" in p else {})))  # fmt: skip
    d.add("Fd", Constant(list(p["Fd"])))
    d.add("force_error", Sum("+-", width=2))  # F̃ = F − Fd
    d.add("impedance", ImpedanceFilter(M=p["M"], B=p["B"], K=p["K"], dt=dt,
                                       force_sign=p.get("force_sign", "on_robot")))  # fmt: skip
    d.add("x0", Sum("++", width=2))  # x0 = xd + xa
    d.add("x0_dot", Sum("++", width=2))
    d.add("x0_ddot", Sum("++", width=2))
    d.add("xi", Sum("+-", width=2))  # e0 = x − x0 = ξ
    d.add("xi_dot", Sum("+-", width=2))  # ė0 = ẋ − ẋ0 = ξ̇
    d.add("lambda_filter", LambdaFilter(Kp=p["Kp"], Kv=p["Kv"], lam=p["lam"], dt=dt))
    d.add("controller", AdaptiveImpedanceController(
        Kp=p["Kp"], Kv=p["Kv"], Gamma=p["Gamma"], l1=p["l1"], l2=p["l2"], g=p["g"],
        theta0=p["theta0"], dt=dt))  # fmt: skip
    wires = [
        ("arm.F", "force_error.u1"), ("Fd.y", "force_error.u2"),
        ("force_error.y", "impedance.F_error"),
        ("trajectory.xd", "x0.u1"), ("impedance.xa", "x0.u2"),
        ("trajectory.xd_dot", "x0_dot.u1"), ("impedance.xa_dot", "x0_dot.u2"),
        ("trajectory.xd_ddot", "x0_ddot.u1"), ("impedance.xa_ddot", "x0_ddot.u2"),
        ("arm.x", "xi.u1"), ("x0.y", "xi.u2"),
        ("arm.x_dot", "xi_dot.u1"), ("x0_dot.y", "xi_dot.u2"),
        ("xi.y", "lambda_filter.e0"), ("xi_dot.y", "lambda_filter.e0_dot"),
        ("x0_ddot.y", "controller.x0_ddot"), ("xi.y", "controller.e0"),
        ("xi_dot.y", "controller.e0_dot"), ("lambda_filter.v", "controller.v"),
        ("arm.q", "controller.q"), ("arm.qd", "controller.qd"),
        ("arm.x_dot", "controller.x_dot"), ("arm.F", "controller.F"),
        ("controller.Fa", "arm.Fa"),
    ]  # fmt: skip
    for source, target in wires:
        d.connect(source, target)
    d.record(*RECORDED)
    return d
