"""The continuous library blocks against independent math.

integrator (method continuous), lti (method continuous), derivative, transfer_fcn and the
continuous forms (dt 0) of the Figure 1 blocks: their functions called directly, and runs
through the simulator's solver checked against closed forms, ``control.forced_response``
and scipy's ``solve_ivp`` of equations written here (or in tests/figure1/reference.py)
from the textbook, not from the blocks.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blocks import Diagram, Members, Simulator
from blocks.engine.continuous import SolverOptions
from blocks.errors import BlockFailure, ParameterError, SingularConfigurationError
from blocks.library import (
    LTI,
    AdaptiveImpedanceController,
    Constant,
    Derivative,
    DiscreteIntegrator,
    Gain,
    ImpedanceFilter,
    LambdaFilter,
    Sine,
    Step,
    Sum,
    Trajectory,
    TransferFcn,
    TwoLinkArm,
)
from tests.figure1 import reference as R
from tests.figure1.build import SCENARIO

TIGHT = SolverOptions(method="dop853", rtol=1e-11, atol=1e-13)


def run(diagram: Diagram, base_step: float, duration: float, solver: SolverOptions = TIGHT):
    return Simulator(diagram, base_step=base_step, solver=solver).run(duration)


def driven(block, source, *, name="b", port="u", record=("b.y",), out="y") -> Diagram:
    """``source``'s output ``out`` wired into ``block``'s input ``port``."""
    d = Diagram()
    d.add("src", source)
    d.add(name, block)
    d.connect(f"src.{out}", f"{name}.{port}")
    d.record(*record)
    return d


def events(results, surface=None):
    """The solver's located events of a run, (t, surface, direction), optionally one surface."""
    found = results.metadata["solver"]["events"]
    return [
        (e["t"], e["surface"], e["direction"]) for e in found if surface in (None, e["surface"])
    ]


# -- integrator, method continuous -----------------------------------------------------------------


def test_continuous_integrator_functions():
    block = DiscreteIntegrator(K=[2.0, -1.0], method="continuous", lower=-1.0, upper=0.5, width=2)
    assert block.sample_time is None and block.continuous_states == 2
    assert not block.has_direct_feedthrough
    # x − upper and x − lower of each component, then the let-go surface of each mode
    assert block.zero_crossing_count == 6
    assert block.initial_state() == (0.0, 0.0, 0.0, 0.0)  # the integrals, then free modes
    u = [(1.0, 1.0)]
    free, held = (0.1, 0.2, 0.0, 0.0), (0.5, -1.0, 1.0, -1.0)
    assert block.output(0.0, free, u) == ((0.1, 0.2),)
    assert block.derivatives(0.0, free, u) == (2.0, -1.0)
    assert block.derivatives(0.0, held, u) == (0.0, 0.0)  # held by the modes
    assert block.zero_crossings(0.0, free, u) == pytest.approx((-0.4, -0.3, 1.1, 1.2, 1.0, 1.0))
    assert block.zero_crossings(0.0, held, u)[4:] == (2.0, 1.0)  # m·K·u: > 0 while pushed out
    # a limit reached: onto it exactly, and held
    reached = (1.0, 0.0, 0.0, -1.0, 0.0, 0.0)
    assert block.on_crossing(0.0, (0.5 - 1e-13, -1.0 + 1e-13, 0.0, 0.0), u, reached) == held
    # the rate turned (m·K·u fell through 0): let go
    assert block.on_crossing(0.0, held, u, (0.0, 0.0, 0.0, 0.0, -1.0, -1.0)) == (0.5, -1.0, 0, 0)
    # at a tick the mode follows the input: K u inward lets go, outward at a limit holds
    assert block.update(0.0, held, [(-1.0, -1.0)]) == (0.5, -1.0, 0.0, 0.0)
    assert block.update(0.0, (0.5, -1.0, 0.0, 0.0), u) == held
    # an infinite limit has no surface
    assert DiscreteIntegrator(method="continuous", upper=1.0).zero_crossing_count == 2
    assert DiscreteIntegrator(method="continuous").zero_crossing_count == 0


def test_continuous_integrator_ramp_is_exact():
    K, u0, x0 = 2.0, 1.5, -0.25
    block = DiscreteIntegrator(K=K, method="continuous", initial=x0, dt=0.0)
    r = run(driven(block, Constant(u0)), 0.1, 2.0)
    np.testing.assert_allclose(r["b.y"][:, 0], x0 + K * u0 * r.t, rtol=0, atol=1e-13)


def test_continuous_integrator_of_a_sine_is_the_cosine():
    # y = K ∫ A sin(2π f t) dt = K A (1 − cos 2π f t) / (2π f)
    K, A, f = 3.0, 0.7, 0.8
    r = run(driven(DiscreteIntegrator(K=K, method="continuous"), Sine(A, f)), 0.01, 3.0)
    w = 2 * math.pi * f
    np.testing.assert_allclose(r["b.y"][:, 0], K * A * (1 - np.cos(w * r.t)) / w, atol=1e-10)


def test_continuous_integrator_reaches_its_limits_at_the_analytic_times():
    # ẏ = K A sin(w t), y(0) = 0, limited to [lower, upper] (w = π: u turns at t = 1, 2, ...)
    K, A, f, upper, lower = 2.0, 1.0, 0.5, 0.5, -0.2
    w = 2 * math.pi * f
    block = DiscreteIntegrator(K=K, method="continuous", upper=upper, lower=lower)
    r = run(driven(block, Sine(A, f)), 0.01, 3.0)
    span = (upper - lower) * w / (K * A)
    # y = K A (1 − cos w t)/w reaches upper; held until u turns at t = 1; then
    # y = upper − K A (1 + cos w t)/w falls to lower; held until t = 2; then
    # y = lower + K A (1 − cos w t)/w rises to upper again.
    t_up = math.acos(1 - upper * w / (K * A)) / w
    t_down = (2 * math.pi - math.acos(-1 + span)) / w
    t_up2 = (2 * math.pi + math.acos(1 - span)) / w
    # reached (b[0] upper rising, b[1] lower falling), let go (b[2], m·K·u falling) as u turns
    expected = [(t_up, "b[0]", 1), (1.0, "b[2]", -1), (t_down, "b[1]", -1), (2.0, "b[2]", -1),
                (t_up2, "b[0]", 1), (3.0, "b[2]", -1)]  # fmt: skip
    found = events(r)
    assert [e[1:] for e in found] == [e[1:] for e in expected]
    for (t, _, _), (t_exact, _, _) in zip(found, expected, strict=True):
        assert t == pytest.approx(t_exact, abs=1e-11)
    y, t = r["b.y"][:, 0], r.t
    assert y.max() == upper and y.min() == lower  # onto the limits, never past them
    assert np.all(y[(t > t_up + 1e-9) & (t < 1.0 - 1e-9)] == upper)
    assert np.all(y[(t > t_down + 1e-9) & (t < 2.0 - 1e-9)] == lower)
    expected = np.select(
        [t <= t_up, t <= 1.0, t <= t_down, t <= 2.0, t <= t_up2],
        [K * A * (1 - np.cos(w * t)) / w, upper, upper - K * A * (1 + np.cos(w * t)) / w, lower,
         lower + K * A * (1 - np.cos(w * t)) / w],
        upper,
    )  # fmt: skip
    np.testing.assert_allclose(y, expected, atol=1e-10)


def test_continuous_integrator_reset_starts_over_at_the_tick():
    # reset = 1 at the tick t = 0.5 only (a pulse of two steps): y = initial + K (t − 0.5) after
    d = Diagram()
    d.add("u", Constant(1.0))
    d.add("on", Step(0.5))
    d.add("off", Step(0.6))
    d.add("pulse", Sum("+-"))
    d.add("b", DiscreteIntegrator(K=2.0, method="continuous", initial=-0.3, reset=True))
    d.connect("u.y", "b.u")
    d.connect("on.y", "pulse.u1")
    d.connect("off.y", "pulse.u2")
    d.connect("pulse.y", "b.reset")
    d.record("b.y")
    r = run(d, 0.1, 1.5)
    t, y = r.t, r["b.y"][:, 0]
    np.testing.assert_allclose(y[t < 0.55], -0.3 + 2.0 * t[t < 0.55], atol=1e-12)  # 0.7 at 0.5
    np.testing.assert_allclose(y[t > 0.55], -0.3 + 2.0 * (t[t > 0.55] - 0.5), atol=1e-12)


def test_continuous_integrator_members_are_the_single_runs():
    K = Members([1.0, -2.0, 0.5])
    upper = Members([0.3, math.inf, 0.2])
    block = DiscreteIntegrator(K=K, method="continuous", upper=upper, lower=-0.5)
    r = run(driven(block, Constant(1.0)), 0.05, 1.0)
    for i, (k, hi) in enumerate(zip(K.values, upper.values, strict=True)):
        single = DiscreteIntegrator(K=k, method="continuous", upper=hi, lower=-0.5)
        alone = run(driven(single, Constant(1.0)), 0.05, 1.0)
        np.testing.assert_allclose(r["b.y"][i], alone["b.y"], atol=1e-12)
        np.testing.assert_allclose(alone["b.y"][:, 0], np.clip(k * r.t, -0.5, hi), atol=1e-12)


def test_continuous_integrator_docstring_example():
    block = DiscreteIntegrator(K=2.0, method="continuous", upper=0.5)
    r = run(driven(block, Constant(1.0)), 0.05, 0.5)
    np.testing.assert_allclose(r["b.y"][:, 0], np.minimum(2.0 * r.t, 0.5), atol=1e-13)
    ((t, surface, direction),) = events(r)
    assert t == pytest.approx(0.25, abs=1e-12) and (surface, direction) == ("b[0]", 1)


def test_continuous_integrator_refuses_other_methods():
    with pytest.raises(ParameterError, match="one of forward_euler, .*, continuous, got 'rk4'"):
        DiscreteIntegrator(method="rk4")


# -- lti, method continuous ------------------------------------------------------------------------


def sine_driven(G: control.StateSpace, omega: float) -> control.StateSpace:
    """G with its first input u1 = sin(ω t) made by an oscillator of its own (states w, with
    w(0) = (0, 1): ẇ1 = ω w2, ẇ2 = −ω w1, u1 = w1), the other inputs left as inputs.

    control.forced_response integrates a state space exactly (matrix exponentials), with
    inputs linear between the points of its grid: a sine made this way, and ramps, are exact.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (G.A, G.B, G.C, G.D))
    n = A.shape[0]
    Aw = np.array([[0.0, omega], [-omega, 0.0]])
    Ai = np.block([[A, B[:, :1] @ np.array([[1.0, 0.0]])], [np.zeros((2, n)), Aw]])
    Bi = np.vstack([B[:, 1:], np.zeros((2, B.shape[1] - 1))])
    Ci = np.hstack([C, D[:, :1] @ np.array([[1.0, 0.0]])])
    Di = D[:, 1:]
    if Bi.shape[1] == 0:  # a SISO G: no input left (a zero one keeps python-control happy)
        Bi, Di = np.zeros((n + 2, 1)), np.zeros((C.shape[0], 1))
    return control.ss(Ai, Bi, Ci, Di)


def response(G, omega, t, u_rest=None):
    """Outputs (p, T) of G, its first input sin(ω t) and the others ``u_rest`` (p, T)."""
    augmented = sine_driven(G, omega)
    x0 = np.r_[np.zeros(augmented.nstates - 2), 0.0, 1.0]
    U = np.zeros((1, len(t))) if u_rest is None else u_rest
    return np.atleast_2d(control.forced_response(augmented, T=t, U=U, X0=x0).outputs)


def test_continuous_lti_second_order_matches_forced_response():
    wn, zeta = 4.0, 0.3
    G = control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2])
    block = LTI(G, method="continuous")
    assert block.continuous_states == 2 and block.sample_time is None
    assert block.discrete_system is None and block.system is G
    assert block.feedthrough_map == {"y": frozenset()}
    r = run(driven(block, Sine(1.0, 0.5)), 0.01, 5.0)
    expected = response(control.ss(G), math.pi, r.t)[0]
    np.testing.assert_allclose(r["b.y"][:, 0], expected, atol=1e-9)
    assert np.ptp(expected) > 1.0


def test_continuous_mimo_lti_matches_forced_response_and_feeds_through_where_d_is_nonzero():
    A = np.array([[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.5], [0.0, 0.0, -3.0]])
    B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 2.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]])
    D = np.array([[0.0, 0.0], [0.0, 0.5]])  # y2 depends directly on u2 only
    G = control.ss(A, B, C, D)
    block = LTI(G, method="continuous", inputs={"a": 1, "b": 1}, outputs={"p": 1, "q": 1})
    assert block.feedthrough_map == {"p": frozenset(), "q": frozenset({"b"})}
    d = Diagram()
    d.add("ua", Sine(1.0, 0.4))
    d.add("ub", Trajectory(xd=["0.5 + 0.2*t"]))
    d.add("b", block)
    d.connect("ua.y", "b.a")
    d.connect("ub.xd", "b.b")
    d.record("b.p", "b.q")
    r = run(d, 0.01, 4.0)
    expected = response(G, 0.8 * math.pi, r.t, np.atleast_2d(0.5 + 0.2 * r.t))
    np.testing.assert_allclose(r["b.p"][:, 0], expected[0], atol=1e-9)
    np.testing.assert_allclose(r["b.q"][:, 0], expected[1], atol=1e-9)
    # the functions: ẋ = A x + B u, y = C x + D u
    x, ua, ub = (0.1, -0.2, 0.3), 0.7, -1.1
    np.testing.assert_allclose(
        block.derivatives(0.0, x, [(ua,), (ub,)]), A @ x + B @ [ua, ub], atol=1e-15
    )
    (p,), (q,) = block.output(0.0, x, [(ua,), (ub,)])
    np.testing.assert_allclose([p, q], C @ x + D @ [ua, ub], atol=1e-15)


def test_continuous_lti_refuses_a_discrete_system_and_a_period():
    with pytest.raises(ParameterError, match="integrates a continuous system, but the system is"):
        LTI(control.tf([1.0], [1.0, -0.5], 0.1), method="continuous")
    with pytest.raises(ParameterError, match="method continuous has no sample period"):
        LTI(control.tf([1.0], [1.0, 1.0]), dt=0.01, method="continuous")
    with pytest.raises(ParameterError, match="lti: dt must be a positive number of seconds"):
        LTI(control.tf([1.0], [1.0, 1.0]), dt=0.0)  # a continuous lti says so: method


def test_a_static_gain_lti_is_a_stateless_continuous_block():
    block = LTI(control.tf([3.0], [1.0]), method="continuous")
    assert block.continuous_states == 0 and not block.is_continuous and block.sample_time is None
    assert block.output(0.0, (), [(2.0,)]) == ((6.0,),)


# -- derivative ------------------------------------------------------------------------------------


def test_derivative_of_a_ramp_and_of_a_sine_are_the_closed_forms():
    tau = 0.05
    block = Derivative(tau=tau)
    assert block.feedthrough_map == {"y": frozenset({"u"})} and block.continuous_states == 1
    # ramp u = a t: y = a (1 − exp(−t/τ))
    a = 3.0
    r = run(driven(Derivative(tau=tau), Trajectory(xd=[f"{a}*t"]), out="xd"), 0.01, 1.0)
    np.testing.assert_allclose(r["b.y"][:, 0], a * (1 - np.exp(-r.t / tau)), atol=1e-10)
    # u = sin(ω t), z(0) = 0: τ ż + z = u, z = (sin ωt − ωτ cos ωt + ωτ e^(−t/τ))/(1 + (ωτ)²)
    f = 2.0
    w = 2 * math.pi * f
    r = run(driven(Derivative(tau=tau), Sine(1.0, f)), 0.005, 2.0)
    t = r.t
    z = (np.sin(w * t) - w * tau * np.cos(w * t) + w * tau * np.exp(-t / tau)) / (
        1 + (w * tau) ** 2
    )
    np.testing.assert_allclose(r["b.y"][:, 0], (np.sin(w * t) - z) / tau, atol=1e-9)
    # the steady state is ω/(1 + (ωτ)²) (cos ωt + ωτ sin ωt): a derivative with a lag
    late = t > 1.0
    steady = w / (1 + (w * tau) ** 2) * (np.cos(w * t) + w * tau * np.sin(w * t))
    np.testing.assert_allclose(r["b.y"][late, 0], steady[late], atol=1e-9)


def test_derivative_members_and_parameters():
    block = Derivative(tau=Members([0.1, 0.2]), initial=1.0)
    y = block.output(0.0, block.initial_state(), [(3.0,)])[0][0]
    np.testing.assert_allclose(y, [20.0, 10.0])
    for bad in (0.0, -1.0, math.inf, Members([0.1, 0.0])):
        with pytest.raises(ParameterError, match="derivative: tau must be a positive, finite"):
            Derivative(tau=bad)


# -- transfer_fcn ----------------------------------------------------------------------------------


def test_transfer_fcn_is_the_continuous_lti_of_its_coefficients():
    num, den = [2.0, 1.0], [0.5, 1.5, 1.0]
    block = TransferFcn(num, den)
    same = LTI(control.tf(num, den), method="continuous")
    for a, b in zip(block.matrices, same.matrices, strict=True):
        np.testing.assert_array_equal(a, b)
    assert block.feedthrough_map == {"y": frozenset()}
    assert TransferFcn([1.0, 0.0], [1.0, 2.0]).feedthrough_map == {"y": frozenset({"u"})}
    r1 = run(driven(block, Sine(1.0, 0.3)), 0.01, 2.0)
    r2 = run(driven(same, Sine(1.0, 0.3)), 0.01, 2.0)
    np.testing.assert_array_equal(r1["b.y"], r2["b.y"])
    assert block.parameters() == {"num": num, "den": den, "x0": None}


@pytest.mark.parametrize(
    ("num", "den", "message"),
    [
        ([1.0, 0.0], [1.0], "improper"),
        ([1.0], [0.0, 1.0], "leading coefficient of den must be non-zero"),
        ([0.0], [1.0, 1.0], "num is all zeros"),
        (["a"], [1.0], "num must be a list of numbers"),
        ([1.0], [1.0, math.nan], "den must be a non-empty list of finite numbers"),
    ],
)
def test_transfer_fcn_refuses_bad_coefficients(num, den, message):
    with pytest.raises(ParameterError, match=message):
        TransferFcn(num, den)


# -- the Figure 1 blocks with dt 0 -----------------------------------------------------------------


def test_figure1_filters_with_dt_0_are_their_continuous_systems():
    imp = ImpedanceFilter(dt=0)
    lam = LambdaFilter(dt=0)
    for block, states in ((imp, 4), (lam, 2)):
        assert block.continuous_time and block.continuous_states == states
        assert block.sample_time is None and block.discrete_system is None
        assert block.continuous_realization is block.system  # a StateSpace runs as written
        assert block.parameters()["dt"] == 0
        assert type(block)(**block.parameters()).continuous_time
    # the discrete forms sample these very systems
    for cls in (ImpedanceFilter, LambdaFilter):
        sampled = cls(dt=0.001)
        np.testing.assert_array_equal(sampled.system.A, cls(dt=0).system.A)
    assert imp.feedthrough_map == ImpedanceFilter().feedthrough_map
    assert lam.feedthrough_map == LambdaFilter().feedthrough_map
    # v̇ + λ v = ë0 + Kv ė0 + Kp e0 with v = ė0 + w: ẇ = −λ w + Kp e0 + (Kv − λ) ė0
    e0, e0d, w = (0.1, -0.2), (0.3, 0.05), (0.7, -0.4)
    got = lam.derivatives(0.0, w, [e0, e0d])
    expected = [-15.0 * w[i] + 30.0 * e0[i] + (15.0 - 15.0) * e0d[i] for i in range(2)]
    np.testing.assert_allclose(got, expected, atol=1e-14)
    # ẍa = M⁻¹(F̃ − B ẋa − K xa) with M, B, K = 1, 10, 25
    xa, xad, F = (0.01, 0.02), (-0.1, 0.3), (2.0, -1.0)
    got = imp.derivatives(0.0, (*xa, *xad), [F])
    expected = [*xad, *(F[i] - 10.0 * xad[i] - 25.0 * xa[i] for i in range(2))]
    np.testing.assert_allclose(got, expected, atol=1e-14)
    with pytest.raises(ParameterError, match="dt 0 means continuous, but method 'tustin'"):
        LambdaFilter(dt=0, method="tustin")


def test_continuous_controller_integrates_the_update_law():
    block = AdaptiveImpedanceController(dt=0)
    sampled = AdaptiveImpedanceController(dt=0.001)
    assert block.continuous_states == 2 and block.sample_time is None
    assert block.feedthrough_map == sampled.feedthrough_map
    q = R.initial_state(SCENARIO)[0:2]
    inputs = [(0.2, -0.1), (0.01, 0.02), (-0.03, 0.04), (0.05, -0.02), tuple(q), (0.1, -0.2),
              (0.05, 0.01), (-1.0, 0.0)]  # fmt: skip
    theta = (0.3, 0.6)
    assert block.output(0.0, theta, inputs) == sampled.output(0.0, theta, inputs)
    # θ̂̇ = −Γ Φᵀ v, Φ the regressor of model.md (the reference's H a + Cx (ẋ − v) + gx)
    x0dd, e0, e0d, v, _, qd, xd, _ = (np.asarray(u) for u in inputs)
    a = x0dd - 15.0 * e0d - 30.0 * e0
    phi = np.column_stack(
        [
            H @ a + Cx @ (xd - v) + gx
            for H, Cx, gx in (
                R.cartesian_model(q, qd, *unit, SCENARIO) for unit in ((1, 0), (0, 1))
            )
        ]
    )
    np.testing.assert_allclose(block.derivatives(0.0, theta, inputs), -0.5 * phi.T @ v, rtol=1e-12)
    assert block.update(0.0, theta, inputs) == theta  # the solver moves θ̂, not the tick
    # the sampled update law is the forward Euler step of the same rate
    step = np.subtract(sampled.update(0.0, theta, inputs), theta) / 0.001
    np.testing.assert_allclose(step, -0.5 * phi.T @ v, rtol=1e-9)


# -- the continuous arm ----------------------------------------------------------------------------


def arm_reference(Fa, duration, **overrides):
    """solve_ivp of the arm with Fa held (reference.arm_rhs, model.md typed in), stopped and
    restarted at every crossing of the wall: the pieces, and the crossing times."""
    p = {**SCENARIO, **overrides}

    def wall(t, s, Fa, p):
        return R.forward_kinematics(s[0:2], p)[0] - p["x1e"]

    wall.terminal = True
    s0 = R.initial_state(p)[0:4]
    t0, pieces, crossings = 0.0, [], []
    while True:
        sol = solve_ivp(R.arm_rhs, (t0, duration), s0, method="DOP853", rtol=1e-12, atol=1e-13,
                        args=(np.asarray(Fa), p), events=wall, dense_output=True)  # fmt: skip
        pieces.append((t0, sol.t[-1], sol.sol))
        if sol.status == 0:
            return pieces, crossings
        crossings.append(sol.t[-1])
        t0 = sol.t[-1] + 1e-12
        s0 = sol.sol(t0)


def piecewise(pieces, t):
    out = np.empty((len(t), 4))
    for i, ti in enumerate(t):
        for lo, hi, sol in pieces:
            if lo <= ti <= hi + 1e-12:
                out[i] = sol(min(ti, hi))
                break
    return out


def arm_diagram(Fa, **arm) -> Diagram:
    d = Diagram()
    d.add("Fa", Constant(list(Fa)))
    d.add("arm", TwoLinkArm(dt=0, **arm))
    d.connect("Fa.y", "arm.Fa")
    d.record("arm.q", "arm.qd", "arm.x", "arm.x_dot", "arm.F")
    return d


def test_continuous_arm_functions_are_the_plant_of_model_md():
    arm = TwoLinkArm(dt=0)
    assert arm.continuous_states == 4 and arm.zero_crossing_count == 1
    assert not arm.has_direct_feedthrough and arm.sample_time is None
    q = R.initial_state(SCENARIO)[0:2]
    assert arm.initial_state() == (*q, 0.0, 0.0, 0.0)  # x1(0) = 0.5 < x1e: no contact
    state = np.array([-1.3, 2.6, 0.4, -0.3])
    Fa = np.array([1.5, -2.0])
    x = R.forward_kinematics(state[:2], SCENARIO)
    x1_dot = (R.jacobian(state[:2], SCENARIO) @ state[2:])[0]
    free = {**SCENARIO, "wall": False}
    # the mode decides, not x1 ≥ x1e (here x1 < x1e): in contact the wall's force law acts
    assert x[0] < SCENARIO["x1e"]
    F1 = -(SCENARIO["be"] * x1_dot + SCENARIO["ke"] * (x[0] - SCENARIO["x1e"]))
    for contact, F in ((0.0, 0.0), (1.0, F1)):
        got = arm.derivatives(0.0, (*state, contact), [tuple(Fa)])
        np.testing.assert_allclose(
            got, R.arm_rhs(0.0, state, Fa + np.array([F, 0.0]), free), rtol=1e-12
        )
        outputs = arm.output(0.0, (*state, contact), [tuple(Fa)])
        np.testing.assert_allclose(outputs[2], x, rtol=1e-14)
        np.testing.assert_allclose(outputs[4], (F, 0.0), rtol=1e-12)
    assert arm.zero_crossings(0.0, (*state, 0.0), [Fa]) == pytest.approx((x[0] - 0.65,))
    assert arm.on_crossing(0.0, (*state, 0.0), [Fa], (1.0,))[4] == 1.0
    assert arm.on_crossing(0.0, (*state, 1.0), [Fa], (-1.0,))[4] == 0.0
    assert arm.on_crossing(0.0, (*state, 1.0), [Fa], (0.0,))[4] == 1.0
    assert TwoLinkArm(dt=0, wall=False).zero_crossing_count == 0
    assert TwoLinkArm(dt=0, X0=(0.7, 0.0)).initial_state()[4] == 1.0  # starts inside the wall
    assert TwoLinkArm(dt=0, X0=(0.7, 0.0), wall=False).initial_state()[4] == 0.0


def test_continuous_arm_refuses_a_singular_configuration():
    arm = TwoLinkArm(dt=0)
    with pytest.raises(SingularConfigurationError, match="singular configuration .* at t = 1.5 s"):
        arm.derivatives(1.5, (0.3, 1e-6, 0.0, 0.0, 0.0), [(0.0, 0.0)])


def test_free_fall_keeps_the_energy_of_model_md():
    # The free arm swings through its stretched-out configuration (q2 through 0 at about
    # 0.82 s), which min_det would stop: nothing here needs J⁻¹, so no minimum.
    r = run(arm_diagram((0.0, 0.0), wall=False, min_det=0.0), 0.01, 3.0)
    q, qd = r["arm.q"], r["arm.qd"]
    energy = np.empty(len(q))
    for i, (qi, qdi) in enumerate(zip(q, qd, strict=True)):
        M, _, _ = R.joint_model(qi, qdi, SCENARIO["m1"], SCENARIO["m2"], SCENARIO)
        elbow = SCENARIO["l1"] * np.sin(qi[0])
        tip = R.forward_kinematics(qi, SCENARIO)[1]
        energy[i] = 0.5 * qdi @ M @ qdi + SCENARIO["g"] * (
            SCENARIO["m1"] * elbow + SCENARIO["m2"] * tip
        )
    assert np.ptp(energy) < 1e-8 * np.abs(energy).max()
    assert np.ptp(q[:, 0]) > 1.0  # it did swing
    assert not np.any(r["arm.F"])


def test_contact_onset_and_release_are_located_as_solve_ivp_does():
    # a constant push towards the wall, against gravity: touch, bounce off, touch again
    Fa = (6.0, 19.0)
    pieces, crossings = arm_reference(Fa, 1.5)
    r = run(arm_diagram(Fa), 0.001, 1.5)
    found = events(r, "arm[0]")
    assert len(crossings) >= 2 and len(found) == len(crossings)
    for (t, _, _), expected in zip(found, crossings, strict=True):  # to a few 1e-12 s
        assert t == pytest.approx(expected, abs=1e-10)
    assert found[0][2] == 1 and found[1][2] == -1
    states = piecewise(pieces, r.t)
    np.testing.assert_allclose(r["arm.q"], states[:, 0:2], atol=1e-10)
    np.testing.assert_allclose(r["arm.qd"], states[:, 2:4], atol=1e-9)
    # the force is on exactly between the located onset and release
    F, t = r["arm.F"][:, 0], r.t
    inside = (t > found[0][0]) & (t < found[1][0])
    assert np.all(F[inside] != 0.0) and np.all(F[t < found[0][0]] == 0.0)


def test_continuous_arm_members_are_the_single_runs():
    ke = Members([500.0, 2000.0])
    r = run(arm_diagram((6.0, 19.0), ke=ke), 0.01, 0.5)
    for i, k in enumerate(ke.values):
        alone = run(arm_diagram((6.0, 19.0), ke=k), 0.01, 0.5)
        np.testing.assert_allclose(r["arm.x"][i], alone["arm.x"], atol=1e-9)


def stretched_out() -> Diagram:
    """The arm pulled up until it is stretched out (singular), a block after it in the order."""
    d = arm_diagram((0.0, 200.0), wall=False)
    d.add("g", Gain(2.0, width=2))
    d.add("sampled", DiscreteIntegrator(dt=0.01, width=2))  # a discrete update after the arm's
    d.connect("arm.x", "g.u")
    d.connect("g.y", "sampled.u")
    return d


def test_the_free_arm_passing_stretched_out_stops_where_it_passes():
    # The same swing with min_det: the first solver stage past q2 = 0 stops it, although
    # no stage may fall within |det J| < min_det as q2 goes through 0.
    with pytest.raises(BlockFailure) as info:
        run(arm_diagram((0.0, 0.0), wall=False), 0.01, 3.0)
    cause = info.value.__cause__
    assert isinstance(cause, SingularConfigurationError) and "at t = 0.8" in str(cause)
    q2 = info.value.results["arm.q"][:, 1]
    assert np.all(q2 > 0.0)  # every row recorded before it on the side the arm started on


@pytest.mark.parametrize("engine", ["interpreted", "python"])
def test_a_singular_configuration_between_ticks_stops_the_run(engine):
    with pytest.raises((BlockFailure, SingularConfigurationError)) as info:
        Simulator(stretched_out(), base_step=0.01, solver=TIGHT, engine=engine).run(2.0)
    error = info.value
    cause = error if isinstance(error, SingularConfigurationError) else error.__cause__
    assert isinstance(cause, SingularConfigurationError)
    # q2 goes straight through 0 between the ticks 0.27 s and 0.28 s (0.32 -> -0.20 rad):
    # the first stage past it, on the other side of the singular configuration, stops it.
    assert "singular configuration" in str(cause) and "at t = 0.27" in str(cause)


@pytest.mark.parametrize("engine", ["interpreted", "python"])
def test_a_block_failing_between_ticks_is_named(engine):
    with pytest.raises(BlockFailure) as info:
        Simulator(stretched_out(), base_step=0.01, solver=TIGHT, engine=engine).run(2.0)
    assert info.value.block == "arm"
    assert isinstance(info.value.__cause__, SingularConfigurationError)


# -- engines ----------------------------------------------------------------------------------


def every_continuous_block() -> Diagram:
    """The blocks of this file in one diagram: limits, a reset, feedthrough, the wall."""
    d = Diagram()
    d.add("s", Sine(1.0, 0.7))
    d.add("on", Step(0.5))
    d.add("off", Step(0.6))
    d.add("pulse", Sum("+-"))
    d.add("i", DiscreteIntegrator(K=2.0, method="continuous", upper=0.3, lower=-0.2, reset=True))
    A, B, C, D = [[-1.0, 2.0], [-2.0, -1.0]], [[1.0], [0.5]], [[1.0, 0.0]], [[0.2]]
    d.add("l", LTI(control.ss(A, B, C, D), method="continuous"))
    d.add("dv", Derivative(tau=0.05))
    d.add("tf", TransferFcn([1.0, 2.0], [1.0, 3.0, 2.0]))
    d.add("Fa", Constant([6.0, 19.0]))
    d.add("arm", TwoLinkArm(dt=0))
    wires = [("s.y", "i.u"), ("on.y", "pulse.u1"), ("off.y", "pulse.u2"), ("pulse.y", "i.reset"),
             ("i.y", "l.u"), ("l.y", "dv.u"), ("dv.y", "tf.u"), ("Fa.y", "arm.Fa")]  # fmt: skip
    for source, target in wires:
        d.connect(source, target)
    d.record("i.y", "l.y", "dv.y", "tf.y", "arm.x", "arm.F")
    return d


def test_the_interpreted_and_the_python_engine_give_the_same_bits():
    # (the compiled engine gives them too, checked by hand: its compile is too slow here)
    solver = SolverOptions(method="dopri5", rtol=1e-8, atol=1e-10)
    runs = [
        Simulator(every_continuous_block(), base_step=0.01, solver=solver, engine=engine).run(1.0)
        for engine in ("interpreted", "python")
    ]
    assert runs[0].metadata["solver"]["events"] == runs[1].metadata["solver"]["events"]
    for name in runs[0].signals:
        np.testing.assert_array_equal(runs[0][name], runs[1][name], err_msg=name)
