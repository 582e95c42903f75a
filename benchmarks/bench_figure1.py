"""Figure 1 from its YAML file against a hand-written loop of the same computation.

Run: ``python benchmarks/bench_figure1.py [--repeat N] [--no-numba] [--profile] [--tiny]``.

The baseline, measured in the same process, is one Python function written by
hand with floats and :mod:`math` (not the generated model, not the blocks): the
same trajectory, the arm with the same RK4 and substeps, the same zero-order-hold
filters, the same controller and update law, recording the same 14 signals each
tick. It is checked to compute the same run as the diagram (arm.x within 1e-9 m)
before it is timed. The report gives seconds per 10 s run and the ratio
diagram / baseline for the generated Python loop (``engine="python"``, goal: at
most 1.5) and the interpreted loop, and the same hand loop compiled with numba
when numba is installed. ``--profile`` splits the interpreted run's time into
the blocks' own ``output``/``update`` calls and the scheduler's work. The
compiled engine against the numba loop: ``benchmarks/bench_compiled.py``.
"""

from __future__ import annotations

import argparse
import cProfile
import math
import pstats
import sys
import time
from pathlib import Path

import numpy as np
from scipy.linalg import expm

from blocks.diagram_file import load_diagram
from blocks.engine.simulator import Simulator

FIGURE1 = Path(__file__).parents[1] / "diagrams" / "figure1.yaml"


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold sampling by the matrix exponential of [[A, B], [0, 0]]."""
    n, m = A.shape[0], B.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = A, B
    e = expm(big * dt)
    return e[:n, :n], e[:n, n:]


def coefficients(p: dict) -> tuple:
    """Every number the loop needs, as floats (computed once, outside the loop)."""
    dt = p["dt"]
    Ai, Bi = zoh(np.array([[0, 1], [-p["K"] / p["M"], -p["B"] / p["M"]]]),
                 np.array([[0], [1 / p["M"]]]), dt)  # fmt: skip
    lam = p["lam"]
    Al, Bl = zoh(np.array([[-lam]]), np.array([[p["Kp"], p["Kv"] - lam]]), dt)
    return (
        p["l1"], p["l2"], p["m1"], p["m2"], p["g"], p["x1e"], p["ke"], p["be"], dt, p["substeps"],
        float(Ai[0, 0]), float(Ai[0, 1]), float(Ai[1, 0]), float(Ai[1, 1]),
        float(Bi[0, 0]), float(Bi[1, 0]), -p["K"] / p["M"], -p["B"] / p["M"], 1 / p["M"],
        float(Al[0, 0]), float(Bl[0, 0]), float(Bl[0, 1]),
        p["Kp"], p["Kv"], p["Gamma"], p["X0"][0], p["X0"][1],
    )  # fmt: skip


def hand_loop(n_ticks: int, c: tuple) -> list:
    """Figure 1 for n_ticks samples, by hand: floats and math only."""
    (l1, l2, m1, m2, g, x1e, ke, be, dt, substeps, a11, a12, a21, a22, b1, b2,
     cx, cv, dm, al, blp, blv, Kp, Kv, Gamma, X01, X02) = c  # fmt: skip
    # inverse kinematics, q2 in (0, pi)
    q2 = math.acos((X01 * X01 + X02 * X02 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2))
    q1 = math.atan2(X02, X01) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    qd1 = qd2 = 0.0
    xa1 = xa2 = va1 = va2 = 0.0  # impedance filter states
    w1 = w2 = 0.0  # lambda filter states
    th1 = th2 = 0.0
    w_1, w_2 = math.pi / 10.0, math.pi / 5.0
    h = dt / substeps
    log = []
    for k in range(n_ticks):
        t = k * dt
        # trajectory
        xd1 = 0.5 + 0.15 * (1.0 - math.cos(w_1 * t))
        xd2 = 0.1 * math.sin(w_2 * t)
        xdd1 = 0.15 * w_1 * math.sin(w_1 * t)
        xdd2 = 0.1 * w_2 * math.cos(w_2 * t)
        xddd1 = 0.15 * w_1 * w_1 * math.cos(w_1 * t)
        xddd2 = -0.1 * w_2 * w_2 * math.sin(w_2 * t)
        # arm outputs at the sample
        c1, s1 = math.cos(q1), math.sin(q1)
        c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
        c2, s2 = math.cos(q2), math.sin(q2)
        J11, J12 = -l1 * s1 - l2 * s12, -l2 * s12
        J21, J22 = l1 * c1 + l2 * c12, l2 * c12
        x1, x2 = J21, l1 * s1 + l2 * s12
        v1, v2 = J11 * qd1 + J12 * qd2, J21 * qd1 + J22 * qd2
        F1 = -(be * v1 + ke * (x1 - x1e)) if x1 >= x1e else 0.0
        F2 = 0.0
        # impedance filter, references, errors, lambda filter
        xaa1 = cx * xa1 + cv * va1 + dm * F1
        xaa2 = cx * xa2 + cv * va2 + dm * F2
        e1, e2 = x1 - (xd1 + xa1), x2 - (xd2 + xa2)
        ed1, ed2 = v1 - (xdd1 + va1), v2 - (xdd2 + va2)
        vv1, vv2 = w1 + ed1, w2 + ed2
        # controller: Phi = J^-T Y(q, qd, alpha, beta)
        a1 = xddd1 + xaa1 - Kv * ed1 - Kp * e1
        a2 = xddd2 + xaa2 - Kv * ed2 - Kp * e2
        det = J11 * J22 - J12 * J21
        r1, r2 = v1 - vv1, v2 - vv2
        be1 = (J22 * r1 - J12 * r2) / det
        be2 = (J11 * r2 - J21 * r1) / det
        sq = qd1 + qd2
        Jd11 = -l1 * c1 * qd1 - l2 * c12 * sq
        Jd12 = -l2 * c12 * sq
        Jd21 = -l1 * s1 * qd1 - l2 * s12 * sq
        Jd22 = -l2 * s12 * sq
        u1 = a1 - (Jd11 * be1 + Jd12 * be2)
        u2 = a2 - (Jd21 * be1 + Jd22 * be2)
        al1 = (J22 * u1 - J12 * u2) / det
        al2 = (J11 * u2 - J21 * u1) / det
        hh = l1 * l2 * s2
        Y11 = l1 * l1 * al1 + g * l1 * c1
        Y12 = (al1 * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c2) + al2 * (l2 * l2 + l1 * l2 * c2)
               - hh * qd2 * be1 - hh * sq * be2 + g * (l1 * c1 + l2 * c12))  # fmt: skip
        Y22 = al1 * (l2 * l2 + l1 * l2 * c2) + al2 * l2 * l2 + hh * qd1 * be1 + g * l2 * c12
        P11 = (J22 * Y11) / det
        P12 = (J22 * Y12 - J21 * Y22) / det
        P21 = (-J12 * Y11) / det
        P22 = (-J12 * Y12 + J11 * Y22) / det
        Fa1 = P11 * th1 + P12 * th2 - F1
        Fa2 = P21 * th1 + P22 * th2 - F2
        log.append((xd1, xd2, xdd1, xdd2, x1, x2, v1, v2, q1, q2, qd1, qd2, F1, F2, xa1, xa2,
                    va1, va2, vv1, vv2, Fa1, Fa2, th1, th2, e1, e2, ed1, ed2))  # fmt: skip
        # updates
        g1 = P11 * vv1 + P21 * vv2
        g2 = P12 * vv1 + P22 * vv2
        th1, th2 = th1 - dt * Gamma * g1, th2 - dt * Gamma * g2
        xa1, va1 = a11 * xa1 + a12 * va1 + b1 * F1, a21 * xa1 + a22 * va1 + b2 * F1
        xa2, va2 = a11 * xa2 + a12 * va2 + b1 * F2, a21 * xa2 + a22 * va2 + b2 * F2
        w1 = al * w1 + blp * e1 + blv * ed1
        w2 = al * w2 + blp * e2 + blv * ed2
        # arm: RK4 with Fa held, the wall acting continuously
        for _ in range(substeps):
            y = (q1, q2, qd1, qd2)
            k1 = arm_rhs(y[0], y[1], y[2], y[3], Fa1, Fa2, l1, l2, m1, m2, g, x1e, ke, be)
            k2 = arm_rhs(y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1],
                         y[2] + 0.5 * h * k1[2], y[3] + 0.5 * h * k1[3],
                         Fa1, Fa2, l1, l2, m1, m2, g, x1e, ke, be)  # fmt: skip
            k3 = arm_rhs(y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1],
                         y[2] + 0.5 * h * k2[2], y[3] + 0.5 * h * k2[3],
                         Fa1, Fa2, l1, l2, m1, m2, g, x1e, ke, be)  # fmt: skip
            k4 = arm_rhs(y[0] + h * k3[0], y[1] + h * k3[1], y[2] + h * k3[2], y[3] + h * k3[3],
                         Fa1, Fa2, l1, l2, m1, m2, g, x1e, ke, be)  # fmt: skip
            q1 = q1 + h / 6.0 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
            q2 = q2 + h / 6.0 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
            qd1 = qd1 + h / 6.0 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
            qd2 = qd2 + h / 6.0 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
            if abs(l1 * l2 * math.sin(q2)) < 1e-3:
                raise ArithmeticError("singular")
    return log


def arm_rhs(q1, q2, qd1, qd2, Fa1, Fa2, l1, l2, m1, m2, g, x1e, ke, be):
    """(q̇, q̈) of M q̈ + C q̇ + G = Jᵀ(Fa + F), from model.md."""
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
    J11, J12 = -l1 * s1 - l2 * s12, -l2 * s12
    J21, J22 = l1 * c1 + l2 * c12, l2 * c12
    x1 = J21
    v1 = J11 * qd1 + J12 * qd2
    F1 = -(be * v1 + ke * (x1 - x1e)) if x1 >= x1e else 0.0
    f1 = Fa1 + F1
    t1 = J11 * f1 + J21 * Fa2
    t2 = J12 * f1 + J22 * Fa2
    hh = m2 * l1 * l2 * s2
    M11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * m2 * l1 * l2 * c2
    M12 = m2 * l2 * l2 + m2 * l1 * l2 * c2
    M22 = m2 * l2 * l2
    r1 = t1 + hh * qd2 * qd1 + hh * (qd1 + qd2) * qd2 - (m1 + m2) * g * l1 * c1 - m2 * g * l2 * c12
    r2 = t2 - hh * qd1 * qd1 - m2 * g * l2 * c12
    det = M11 * M22 - M12 * M12
    return (qd1, qd2, (M22 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det)


def best_of(fns: dict, repeat: int) -> dict:
    """The best time of each function over ``repeat`` rounds, the functions interleaved.

    Interleaving spreads the noise of a shared machine over all of them alike.
    """
    best = {name: math.inf for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def scenario_of(file) -> dict:
    b = file.diagram.blocks
    arm, imp, lam, ctrl = b["arm"], b["impedance"], b["lambda_filter"], b["controller"]
    return {
        "l1": arm.l1, "l2": arm.l2, "m1": arm.m1, "m2": arm.m2, "g": arm.g, "x1e": arm.x1e,
        "ke": arm.ke, "be": arm.be, "dt": arm.dt, "substeps": arm.substeps,
        "M": imp.M, "B": imp.B, "K": imp.K, "lam": lam.lam, "Kp": ctrl.Kp, "Kv": ctrl.Kv,
        "Gamma": ctrl.Gamma, "X0": arm.X0,
    }  # fmt: skip


def kernels_only(file, n_ticks: int) -> float:
    """Seconds for the blocks' own calls: Figure 1's wiring called directly, no scheduler.

    The same ``output``/``update`` methods as the interpreted run, in its
    feedthrough order, with the values passed by hand and the same 14 signals
    logged; what the interpreted run takes beyond this is the scheduler's
    dispatch, slot copies and finite check.
    """
    blocks = file.diagram.blocks
    k = {name: (blocks[name].output, blocks[name].update) for name in blocks if name != "recorder"}
    dt = file.base_step
    start = time.perf_counter()
    s_arm, s_imp = blocks["arm"].initial_state(), blocks["impedance"].initial_state()
    s_lam, s_ctl = blocks["lambda_filter"].initial_state(), blocks["controller"].initial_state()
    (traj, _), (arm, arm_up), (fd, _) = k["trajectory"], k["arm"], k["Fd"]
    (ferr, _), (imp, imp_up), (lam, lam_up) = k["force_error"], k["impedance"], k["lambda_filter"]
    (ctl, ctl_up), (x0s, _), (x0d, _) = k["controller"], k["x0"], k["x0_dot"]
    (x0dd, _), (xis, _), (xid, _) = k["x0_ddot"], k["xi"], k["xi_dot"]
    log = []
    for i in range(n_ticks):
        t = i * dt
        xd, xd_dot, xd_ddot = traj(t, (), ())
        q, qd, x, x_dot, F = arm(t, s_arm, ())
        (Fd,) = fd(t, (), ())
        (Fe,) = ferr(t, (), (F, Fd))
        xa, xa_dot, xa_ddot = imp(t, s_imp, (Fe,))
        (x0,) = x0s(t, (), (xd, xa))
        (x0_dot,) = x0d(t, (), (xd_dot, xa_dot))
        (x0_ddot,) = x0dd(t, (), (xd_ddot, xa_ddot))
        (xi,) = xis(t, (), (x, x0))
        (xi_dot,) = xid(t, (), (x_dot, x0_dot))
        (v,) = lam(t, s_lam, (xi, xi_dot))
        ctl_in = (x0_ddot, xi, xi_dot, v, q, qd, x_dot, F)
        Fa, theta = ctl(t, s_ctl, ctl_in)
        log.append((xd, xd_dot, x, x_dot, q, qd, F, xa, xa_dot, v, Fa, theta, xi, xi_dot))
        s_imp = imp_up(t, s_imp, (Fe,))
        s_lam = lam_up(t, s_lam, (xi, xi_dot))
        s_ctl = ctl_up(t, s_ctl, ctl_in)
        s_arm = arm_up(t, s_arm, (Fa,))
    return time.perf_counter() - start


def profile_split(file) -> None:
    """Share of the interpreted run's time in the blocks' calls vs the scheduler loop."""
    sim = Simulator(file.diagram, base_step=file.base_step, engine="interpreted")
    prof = cProfile.Profile()
    prof.enable()
    sim.run(file.duration)
    prof.disable()
    stats = pstats.Stats(prof)
    total = stats.total_tt
    per_file: dict[str, float] = {}
    for (filename, _line, _name), (_cc, _nc, tt, _ct, _callers) in stats.stats.items():
        key = filename.split("blocks/")[-1] if "blocks/" in filename else filename
        per_file[key] = per_file.get(key, 0.0) + tt
    print(f"\nprofile (cProfile inflates call-heavy code; shares, not times): total {total:.2f} s")
    for key, tt in sorted(per_file.items(), key=lambda kv: -kv[1])[:12]:
        print(f"  {100 * tt / total:5.1f} %  {key}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-numba", action="store_true")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--substeps", type=int, default=None, help="override the arm's substeps")
    parser.add_argument(
        "--tiny", action="store_true", help="50 ms simulated, once, no numba (a smoke test)"
    )
    args = parser.parse_args(argv)
    if args.tiny:
        args.repeat, args.no_numba = 1, True

    overrides = {"arm.substeps": str(args.substeps)} if args.substeps else None
    file = load_diagram(FIGURE1, overrides=overrides)
    p = scenario_of(file)
    duration = 0.05 if args.tiny else file.duration
    n_ticks = round(duration / file.base_step) + 1
    c = coefficients(p)

    results = Simulator(file.diagram, base_step=file.base_step, engine="python").run(duration)
    log = np.array(hand_loop(n_ticks, c))
    gap = np.abs(log[:, 4:6] - results["arm.x"]).max()
    print(f"Figure 1, {duration:g} s at {file.base_step * 1e3:g} ms, "
          f"arm RK4 with {p['substeps']} substep(s)")  # fmt: skip
    print(f"hand loop vs diagram: max |arm.x difference| = {gap:.2e} m")
    if gap > 1e-9:
        print("the hand loop does not compute what the diagram does", file=sys.stderr)
        return 1

    generated = Simulator(file.diagram, base_step=file.base_step, engine="python")
    interpreted = Simulator(file.diagram, base_step=file.base_step, engine="interpreted")

    def yaml_run():
        f = load_diagram(FIGURE1, overrides=overrides)
        Simulator(f.diagram, base_step=f.base_step, engine="python").run(duration)

    timed = {
        "hand": lambda: hand_loop(n_ticks, c),
        "generated": lambda: generated.run(duration),
        "interpreted": lambda: interpreted.run(duration),
        "yaml": yaml_run,
        "kernels": lambda: kernels_only(file, n_ticks),
    }
    best = best_of(timed, args.repeat)
    t_hand, t_diag = best["hand"], best["generated"]
    t_int, t_yaml, t_kern = best["interpreted"], best["yaml"], best["kernels"]

    def row(label: str, seconds: float, note: str = "") -> None:
        print(f"{label:<34s}{seconds:7.3f} s   ratio {seconds / t_hand:5.2f}{note}")

    print(f"{'hand-written Python loop':<34s}{t_hand:7.3f} s")
    row("diagram run, engine='python'", t_diag, "  (goal <= 1.5)")
    called = ", ".join(generated._runner.trace.opaque) or "none"
    print(f"   blocks the generated loop calls as they are (not traced): {called}")
    row("YAML load + build + run (python)", t_yaml)
    row("diagram run, interpreted loop", t_int)
    alone = "  its blocks' calls alone"
    print(
        f"{alone:<34s}{t_kern:7.3f} s   "
        f"({100 * t_kern / t_int:.0f} % of it; scheduler {1e6 * (t_int - t_kern) / n_ticks:.1f} "
        "µs per tick)"
    )
    if not args.no_numba:
        try:
            import numba
        except ImportError:
            print("numba not installed: no compiled baseline")
        else:
            rhs = numba.njit(cache=False)(arm_rhs)
            globals()["arm_rhs"] = rhs
            jitted = numba.njit(cache=False)(hand_loop)
            jitted(10, c)  # compile
            t_jit = best_of({"jit": lambda: jitted(n_ticks, c)}, args.repeat)["jit"]
            globals()["arm_rhs"] = arm_rhs.py_func if hasattr(arm_rhs, "py_func") else arm_rhs
            print(f"{'the same loop under numba':<34s}{t_jit:7.3f} s   diagram / numba "
                  f"{t_diag / t_jit:.1f}")  # fmt: skip
    if args.profile:
        profile_split(file)
    return 0


if __name__ == "__main__":
    sys.exit(main())
