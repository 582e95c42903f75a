"""The continuous Figure 1, compiled, against the same right-hand side written by hand.

Run: ``python benchmarks/bench_continuous.py [--repeat N] [--tiny]``.

``--tiny`` runs 20 ms, once, on the python engine and the hand loop as Python
(nothing compiled): a smoke test of the script, whose figures mean nothing.

Everything is measured in this one process, best of ``--repeat`` rounds:

1. ``diagrams/figure1_continuous.yaml`` (10 s, recorded at 1 ms) with
   ``engine="compiled"``, the run as a user calls it (results included), under
   ``dopri5`` and ``dop853`` at the file's tolerances.
2. The baseline: the same closed loop written by hand with floats and
   :mod:`math` (the equations of ``tests/figure1/reference.py``, the wall a mode
   switched at located crossings), compiled with numba and integrated by the
   same solver source (:func:`blocks.engine.continuous.interval.interval_source`)
   over the same 1 ms intervals, its states logged into a preallocated array:
   what a user who wrote the loop by hand in numba would run. Goal: blocks
   ≤ 2× this.
3. The user's other baseline: ``scipy.integrate.solve_ivp`` (DOP853, same
   tolerances) of the hand-written numpy right-hand side in
   ``tests/figure1/reference.py``, with its wall crossings as events.

Steps and right-hand-side evaluations are reported beside each time, and the
largest difference of the end-effector position between blocks and the hand
loop (they integrate the same equations with the same method: round-off).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
DIAGRAM = ROOT / "diagrams" / "figure1_continuous.yaml"

HAND_SOURCE = """
@njit(cache=False, nogil=True, error_model="numpy")
def rhs(t, y, args, out):
    P, mode = args
    l1, l2, m1, m2, g, x1e, ke, be = P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7]
    Mi, Bi, Ki, Kp, Kv, lam, Gam = P[8], P[9], P[10], P[11], P[12], P[13], P[14]
    q1, q2, qd1, qd2 = y[0], y[1], y[2], y[3]
    xa1, xa2, xad1, xad2 = y[4], y[5], y[6], y[7]
    w1, w2, th1, th2 = y[8], y[9], y[10], y[11]
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
    x1 = l1 * c1 + l2 * c12
    x2 = l1 * s1 + l2 * s12
    J11, J12 = -l1 * s1 - l2 * s12, -l2 * s12
    J21, J22 = l1 * c1 + l2 * c12, l2 * c12
    v1x = J11 * qd1 + J12 * qd2
    v2x = J21 * qd1 + J22 * qd2
    F1 = mode[0] * (-(be * v1x + ke * (x1 - x1e)))
    F2 = 0.0
    xadd1 = (F1 - Bi * xad1 - Ki * xa1) / Mi
    xadd2 = (F2 - Bi * xad2 - Ki * xa2) / Mi
    om1, om2 = math.pi / 10, math.pi / 5
    xd1 = 0.5 + 0.15 * (1 - math.cos(om1 * t))
    xd2 = 0.1 * math.sin(om2 * t)
    xdd1 = 0.15 * om1 * math.sin(om1 * t)
    xdd2 = 0.1 * om2 * math.cos(om2 * t)
    xddd1 = 0.15 * om1 * om1 * math.cos(om1 * t)
    xddd2 = -0.1 * om2 * om2 * math.sin(om2 * t)
    e1, e2 = x1 - (xd1 + xa1), x2 - (xd2 + xa2)
    ed1, ed2 = v1x - (xdd1 + xad1), v2x - (xdd2 + xad2)
    v1, v2 = ed1 + w1, ed2 + w2
    a1 = xddd1 + xadd1 - Kv * ed1 - Kp * e1
    a2 = xddd2 + xadd2 - Kv * ed2 - Kp * e2
    det = J11 * J22 - J12 * J21
    r1, r2 = v1x - v1, v2x - v2
    b1 = (J22 * r1 - J12 * r2) / det
    b2 = (-J21 * r1 + J11 * r2) / det
    w12 = qd1 + qd2
    Jd11 = -l1 * c1 * qd1 - l2 * c12 * w12
    Jd12 = -l2 * c12 * w12
    Jd21 = -l1 * s1 * qd1 - l2 * s12 * w12
    Jd22 = -l2 * s12 * w12
    u1 = a1 - (Jd11 * b1 + Jd12 * b2)
    u2 = a2 - (Jd21 * b1 + Jd22 * b2)
    al1 = (J22 * u1 - J12 * u2) / det
    al2 = (-J21 * u1 + J11 * u2) / det
    # joint torques of unit masses: m1 = 1 (elbow), m2 = 1 (end effector)
    t11 = l1 * l1 * al1 + g * l1 * c1
    t12 = 0.0
    M11 = l1 * l1 + l2 * l2 + 2 * l1 * l2 * c2
    M12 = l2 * l2 + l1 * l2 * c2
    M22 = l2 * l2
    h = l1 * l2 * s2
    t21 = M11 * al1 + M12 * al2 - h * qd2 * b1 - h * w12 * b2 + g * l1 * c1 + g * l2 * c12
    t22 = M12 * al1 + M22 * al2 + h * qd1 * b1 + g * l2 * c12
    # Phi column i = J^-T tau_i
    P11 = (J22 * t11 - J21 * t12) / det
    P21 = (-J12 * t11 + J11 * t12) / det
    P12 = (J22 * t21 - J21 * t22) / det
    P22 = (-J12 * t21 + J11 * t22) / det
    Fa1 = P11 * th1 + P12 * th2 - F1
    Fa2 = P21 * th1 + P22 * th2 - F2
    # the arm with the true masses
    A11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2 * m2 * l1 * l2 * c2
    A12 = m2 * l2 * l2 + m2 * l1 * l2 * c2
    A22 = m2 * l2 * l2
    hm = m2 * l1 * l2 * s2
    G1 = (m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12
    G2 = m2 * g * l2 * c12
    f1, f2 = Fa1 + F1, Fa2 + F2
    r1 = J11 * f1 + J21 * f2 - (-hm * qd2 * qd1 - hm * w12 * qd2) - G1
    r2 = J12 * f1 + J22 * f2 - (hm * qd1 * qd1) - G2
    dA = A11 * A22 - A12 * A12
    out[0], out[1] = qd1, qd2
    out[2] = (A22 * r1 - A12 * r2) / dA
    out[3] = (-A12 * r1 + A11 * r2) / dA
    out[4], out[5], out[6], out[7] = xad1, xad2, xadd1, xadd2
    out[8] = -lam * w1 + Kp * e1 + (Kv - lam) * ed1
    out[9] = -lam * w2 + Kp * e2 + (Kv - lam) * ed2
    out[10] = -Gam * (P11 * v1 + P21 * v2)
    out[11] = -Gam * (P12 * v1 + P22 * v2)


@njit(cache=False, nogil=True, error_model="numpy")
def crossings(t, y, args, out):
    P = args[0]
    out[0] = P[0] * math.cos(y[0]) + P[1] * math.cos(y[0] + y[1]) - P[5]


@njit(cache=False, nogil=True, error_model="numpy")
def apply_events(t, y, args, crossed):
    mode = args[1]
    if crossed[0] > 0.0:
        mode[0] = 1.0
    elif crossed[0] < 0.0:
        mode[0] = 0.0


@njit(cache=False, nogil=True, error_model="numpy")
def time_sources(t, y, args):
    pass


@njit(cache=False, nogil=True, error_model="numpy")
def hand_loop(n, dt, y, P, mode, method, rtol, atol, log, stats, memory):
    events = np.zeros((64, 3))
    counts = np.zeros(1, dtype=np.int64)
    carry = np.zeros(carry_size(12, 1))  # the solver's steps go on across the ticks
    times = np.zeros(0)  # no held sources
    h = 0.0
    for k in range(n):
        log[k, :12] = y
        log[k, 12] = mode[0]
        status, t, h = integrate_interval(method, k * dt, (k + 1) * dt, y, h, (P, mode),
                                          rtol, atol, np.inf, stats, 100000, events, counts,
                                          memory, carry, 1 if k == 0 else 0, np.inf, times)
        if status != 0:
            return k
    return n
"""


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def hand_module(compiled: bool = True):
    """The hand loop and the solver, compiled with numba (or, not ``compiled``, as Python)."""
    from blocks.engine.continuous.interval import interval_source

    if compiled:
        import numba

        njit = numba.njit
    else:

        def njit(*args, **options):
            return lambda function: function

    namespace = {"np": np, "math": math, "njit": njit}
    exec(compile(HAND_SOURCE, "<hand rhs>", "exec"), namespace)  # our own benchmark source
    decorator = '@njit(cache=False, nogil=True, error_model="numpy")'
    exec(compile(interval_source(decorator), "<solver>", "exec"), namespace)
    return namespace


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--tiny", action="store_true", help="20 ms, python engine (a smoke test)")
    options = parser.parse_args(argv)
    if options.tiny:
        options.repeat = 1
    if options.tiny or "BLOCKS_CACHE_DIR" in os.environ:
        measure(options)
        return
    with tempfile.TemporaryDirectory(prefix="blocks-bench-") as cache:  # cold, removed after
        os.environ["BLOCKS_CACHE_DIR"] = cache
        try:
            measure(options)
        finally:
            del os.environ["BLOCKS_CACHE_DIR"]


def measure(options: argparse.Namespace) -> None:
    """The table, for the parsed ``options``."""
    from blocks import Simulator
    from blocks.diagram_file.loader import load_diagram
    from blocks.engine.continuous import SolverOptions
    from blocks.engine.continuous.interval import fresh_memory
    from blocks.engine.solver import METHODS
    from tests.figure1 import reference

    loaded = load_diagram(DIAGRAM)
    base = loaded.solver
    p = {**reference.SCENARIO}
    P = np.array([p["l1"], p["l2"], p["m1"], p["m2"], p["g"], p["x1e"], p["ke"], p["be"],
                  p["M"], p["B"], p["K"], p["Kp"], p["Kv"], p["lam"], p["Gamma"]])  # fmt: skip
    y0 = reference.initial_state(p)
    dt = loaded.base_step
    duration = 0.02 if options.tiny else loaded.duration
    engine = "python" if options.tiny else "compiled"
    n = round(duration / dt)
    print(f"continuous Figure 1: {duration} s, {n} intervals of {dt * 1e3:g} ms, "
          f"rtol {base.rtol:g}, atol {base.atol:g}; blocks' engine {engine}")  # fmt: skip
    ns = hand_module(compiled=not options.tiny)
    for method in ("dopri5", "dop853"):
        opts = SolverOptions(method, base.rtol, base.atol)
        sim = Simulator(loaded.diagram, base_step=dt, engine=engine, solver=opts)
        t0 = time.perf_counter()
        sim.prepare(n + 1)
        prepare = time.perf_counter() - t0
        results = sim.run(duration)
        blocks_time = best(lambda sim=sim: sim.run(duration), options.repeat)
        meta = sim.run(duration).metadata["solver"]

        log = np.zeros((n, 13))
        stats = np.zeros(6, dtype=np.int64)

        def hand(log=log, stats=stats, method=method, opts=opts):
            stats[:] = 0
            ns["hand_loop"](n, dt, y0.copy(), P, np.zeros(1), METHODS[method],
                            opts.rtol, opts.atol, log, stats, fresh_memory(1))  # fmt: skip

        hand()  # compiles
        hand_time = best(hand, options.repeat)
        x_hand = np.array([reference.forward_kinematics(s[:2], p) for s in log])
        x_blocks = results["arm.x"][:n]
        diff = np.max(np.abs(x_blocks - x_hand))
        print(f"  {method}: blocks {engine} {blocks_time * 1e3:.1f} ms "
              f"({meta['steps']} steps, {meta['rhs_evaluations']} evaluations, "
              f"first compile {prepare:.1f} s); hand {'Python' if options.tiny else 'numba'} "
              f"{hand_time * 1e3:.1f} ms "
              f"({stats[0]} steps, {stats[2]} evaluations); ratio {blocks_time / hand_time:.2f}; "
              f"max |x_blocks - x_hand| {diff:.1e} m")  # fmt: skip
    scipy_time = best(lambda: reference.solve(duration, rtol=base.rtol, atol=base.atol), 1)
    print(f"  scipy solve_ivp DOP853 of the numpy right-hand side: {scipy_time * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
