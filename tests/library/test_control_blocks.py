"""pid, integrator, product and lookup_table against independent math.

Each block is checked against a closed form or a plain loop written here from the
textbook recurrences (not from the block's own formulation), and its parameter checks
against the ParameterError they should give.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks import Diagram, Members, Simulator
from blocks.errors import BlockFailure, ParameterError
from blocks.library import (
    LTI,
    PID,
    Constant,
    DiscreteIntegrator,
    LookupTable,
    Product,
    Step,
    Sum,
)


def out(block, *inputs, state=None):
    return block.output(0.0, block.initial_state() if state is None else state, list(inputs))


def drive(block, inputs):
    """Run one block by hand: ``inputs[k]`` is the list of port values at hit k; returns y[k]."""
    state = block.initial_state()
    rows = []
    for ports in inputs:
        (y,) = block.output(0.0, state, ports)
        rows.append(y)
        state = block.update(0.0, state, ports)
    return np.array(rows)


# -- pid ------------------------------------------------------------------------------------


def hand_pid_loop(method, Kp, Ki, Kd, Tf, T, lower, upper, r, a):
    """A PID in closed loop with the plant y[k+1] = a·y[k] + (1 − a)·u[k], by the textbook.

    Integral: I[k] = I[k−1] + Ki·T·(e[k−1] | e[k] | (e[k] + e[k−1])/2), held while the
    output is limited and the error would drive it further (clamping). Derivative: the
    difference equation of Kd·s/(Tf·s + 1) with s replaced by (z−1)/T, (z−1)/(Tz) or
    2(z−1)/(T(z+1)).
    """
    y = 0.0
    S = 0.0  # the integral accumulated through the previous hit
    D = e_prev = 0.0
    us, ys = [], []
    for rk in r:
        e = rk - y
        if method == "forward_euler":
            integral = S
            D = ((Tf - T) * D + Kd * (e - e_prev)) / Tf
        elif method == "backward_euler":
            integral = S + Ki * T * e
            D = (Tf * D + Kd * (e - e_prev)) / (Tf + T)
        else:
            integral = S + Ki * T * e / 2
            D = ((2 * Tf - T) * D + 2 * Kd * (e - e_prev)) / (2 * Tf + T)
        v = Kp * e + integral + D
        u = min(max(v, lower), upper)
        increment = Ki * T * e
        clamped = (v > upper and increment > 0) or (v < lower and increment < 0)
        if not clamped:
            S = S + Ki * T * e
        us.append(u)
        ys.append(y)
        y = a * y + (1 - a) * u
        e_prev = e
    return np.array(us), np.array(ys)


def pid_loop(pid, tau, T, step_time=0.05):
    d = Diagram("pid loop")
    d.add("r", Step(step_time=step_time, final=1.0))
    d.add("err", Sum("+-"))
    d.add("pid", pid)
    d.add("plant", LTI(control.tf([1.0], [tau, 1.0]), dt=T))
    d.connect("r.y", "err.u1")
    d.connect("plant.y", "err.u2")
    d.connect("err.y", "pid.e")
    d.connect("pid.u", "plant.u")
    d.record("pid.u", "plant.y", "r.y")
    return d


@pytest.mark.parametrize("method", ["forward_euler", "backward_euler", "trapezoidal"])
@pytest.mark.parametrize("limits", [(-math.inf, math.inf), (-2.0, 2.5)])
def test_pid_step_response_of_a_first_order_plant_matches_a_hand_loop(method, limits):
    Kp, Ki, Kd, Tf, T, tau = 2.0, 3.0, 0.05, 0.03, 0.01, 0.5
    pid = PID(Kp, Ki, Kd, Tf, dt=T, lower=limits[0], upper=limits[1], method=method)
    results = Simulator(pid_loop(pid, tau, T)).run(3.0)
    r = results["r.y"][:, 0]
    u, y = hand_pid_loop(method, Kp, Ki, Kd, Tf, T, *limits, r, math.exp(-T / tau))
    np.testing.assert_allclose(results["pid.u"][:, 0], u, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(results["plant.y"][:, 0], y, rtol=1e-9, atol=1e-12)
    assert abs(y[-1] - 1.0) < 0.02  # the integral removes the steady-state error
    if math.isfinite(limits[1]):
        assert u.max() == limits[1]  # the derivative kick hits the limit


def integral_states(pid, errors):
    """The integral state xi[k] after each hit of a held error sequence, and u[k]."""
    state = pid.initial_state()
    integrals, u = [], []
    for e in errors:
        u.append(pid.output(0.0, state, [(e,)])[0][0])
        state = pid.update(0.0, state, [(e,)])
        integrals.append(state[0])
    return np.array(integrals), np.array(u)


def test_pid_anti_windup_keeps_the_integral_bounded():
    """A held error pushes u into its limit: the integral stops growing, u leaves at once."""
    T, Ki, upper = 0.01, 5.0, 1.0
    pid = PID(Kp=0.5, Ki=Ki, dt=T, lower=-upper, upper=upper)
    integrals, u = integral_states(pid, [1.0] * 500 + [-0.2] * 3)
    # Kp·e = 0.5 alone; the integral grows until v exceeds 1 (after 0.5/(Ki·T) = 10 hits).
    assert max(integrals) == pytest.approx(0.5 + Ki * T, abs=1e-12)
    assert integrals[499] == integrals[20]
    # Without clamping the integral would be 500·Ki·T = 25 and u would stay at the limit
    # for 25/(0.2·Ki·T) more hits; with it, u leaves the limit at the first negative error.
    assert u[499] == upper
    assert u[500] == pytest.approx(-0.1 + integrals[499], abs=1e-12)
    assert u[500] < upper


HELD = {"Kp": 0.5, "Ki": 4.0, "dt": 0.01, "lower": -1.0, "upper": 1.0}


def test_the_pids_own_limits_stop_windup_by_clamping():
    """A held error e: xi grows by Ki·T·e a hit until v = Kp·e + xi passes upper, then stops.

    Closed form: xi[k] = (k + 1)·Ki·T·e for k < k0, then Ki·T·e·k0 for ever, where
    k0 = floor((upper − Kp·e)/(Ki·T·e)) + 1 is the first hit at which v exceeds upper.
    """
    e, n = 0.8, 20_000  # 200 s of saturation
    Ki, T = HELD["Ki"], HELD["dt"]
    xi, u = integral_states(PID(**HELD), [e] * n)
    k0 = math.floor((HELD["upper"] - HELD["Kp"] * e) / (Ki * T * e)) + 1
    k = np.arange(n)
    expected = np.where(k < k0, (k + 1) * Ki * T * e, k0 * Ki * T * e)
    np.testing.assert_allclose(xi, expected, rtol=1e-12, atol=0)
    assert np.all(u[k0:] == HELD["upper"])
    assert PID(**HELD).anti_windup == "clamping"  # the default


def test_without_anti_windup_the_integral_winds_up():
    e, n = 0.8, 20_000
    xi, u = integral_states(PID(**HELD, anti_windup="none"), [e] * n)
    np.testing.assert_allclose(xi, (np.arange(n) + 1) * HELD["Ki"] * HELD["dt"] * e, rtol=1e-12)
    assert xi[-1] == pytest.approx(640.0)  # 200 s of Ki·e: u stays at the limit long after
    assert np.all(u[30:] == HELD["upper"])
    # A PID without limits of its own winds up alike, whatever limits u downstream.
    unlimited = {k: v for k, v in HELD.items() if k not in ("lower", "upper")}
    assert np.array_equal(integral_states(PID(**unlimited), [e] * n)[0], xi)


@pytest.mark.parametrize("Kb", [2.0, 50.0])
def test_back_calculation_tracks_the_limit_with_the_closed_form(Kb):
    """Saturated, xi[k+1] = xi[k] + T·(Ki·e + Kb·(upper − v[k])), v[k] = Kp·e + xi[k]:

    a first-order recurrence xi[k] = xi* + (xi[k0] − xi*)·(1 − T·Kb)^(k − k0) towards
    xi* = upper − Kp·e + Ki·e/Kb, from the first saturated hit k0.
    """
    e, n = 0.8, 5_000
    Kp, Ki, T, upper = HELD["Kp"], HELD["Ki"], HELD["dt"], HELD["upper"]
    pid = PID(**HELD, anti_windup="back_calculation", Kb=Kb)
    xi, u = integral_states(pid, [e] * n)
    before = np.concatenate([[0.0], xi[:-1]])  # the state at each hit
    k0 = int(np.argmax(Kp * e + before > upper))
    assert k0 == math.floor((upper - Kp * e) / (Ki * T * e)) + 1
    np.testing.assert_allclose(before[:k0], np.arange(k0) * Ki * T * e, rtol=1e-12)
    fixed = upper - Kp * e + Ki * e / Kb
    k = np.arange(k0, n)
    closed = fixed + (before[k0] - fixed) * (1 - T * Kb) ** (k - k0)
    np.testing.assert_allclose(before[k0:], closed, rtol=1e-12, atol=1e-12)
    assert before[-1] == pytest.approx(fixed, rel=1e-9)
    assert np.all(u[k0:] == upper)


def test_after_a_long_saturation_each_anti_windup_leaves_the_limit_as_its_state_says():
    """200 s at the limit, then the error reverses to −0.2: with clamping (xi held at 0.608)
    and back-calculation (Kb = 50: xi* = 0.664) u leaves the limit at the first hit;
    without anti-windup xi = 640 unwinds by Ki·T·0.2 = 0.008 a hit, u held for 79,864."""
    errors = [0.8] * 20_000 + [-0.2] * 2_000
    for mode, extra in (("clamping", {}), ("back_calculation", {"Kb": 50.0})):
        _, u = integral_states(PID(**HELD, anti_windup=mode, **extra), errors)
        assert u[19_999] == HELD["upper"] and u[20_000] < HELD["upper"], mode
    _, u = integral_states(PID(**HELD, anti_windup="none"), errors)
    assert np.all(u[20_000:] == HELD["upper"])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"anti_windup": "clamp"}, r"pid: anti_windup must be clamping, back_calculation or"),
        ({"anti_windup": "back_calculation", "Kb": 0.0}, r"pid: Kb must be positive"),
        ({"anti_windup": "back_calculation", "Kb": 300.0}, r"pid: Kb·dt must be below 2"),
        ({"anti_windup": "back_calculation", "Kb": math.nan}, r"pid: Kb must be a number"),
    ],
)
def test_pid_refuses_bad_anti_windup(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        PID(**kwargs)


def test_kb_is_checked_only_where_it_acts():
    assert PID(dt=5.0).Kb == 1.0  # Kb·dt = 5, but the default clamping does not use Kb


def test_pid_backward_euler_with_tf_zero_is_the_plain_backward_difference():
    pid = PID(Kp=0.0, Ki=0.0, Kd=0.2, Tf=0.0, dt=0.1, method="backward_euler")
    e = np.sin(np.arange(40) * 0.3)
    u = drive(pid, [[(x,)] for x in e])[:, 0]
    np.testing.assert_allclose(u, 0.2 * np.diff(e, prepend=0.0) / 0.1, rtol=1e-12, atol=1e-12)


def test_pid_vector_with_per_component_gains():
    pid = PID(Kp=[1.0, -2.0], Ki=[0.0, 1.0], dt=0.5, width=2)
    rows = drive(pid, [[(1.0, 1.0)]] * 3)
    np.testing.assert_allclose(rows, [[1.0, -2.0], [1.0, -1.5], [1.0, -1.0]])
    assert pid.feedthrough_map == {"u": frozenset({"e"})}


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"Kd": 1, "Tf": 0.005, "dt": 0.01}, r"pid: Tf must exceed 0.005 s for method forward_"),
        ({"Kd": 1, "Tf": 0.0, "method": "trapezoidal"}, r"pid: Tf must exceed 0.0 s for method"),
        ({"Kd": 1, "Tf": -1.0, "method": "backward_euler"}, r"pid: Tf must be at least 0"),
        ({"Kd": Members([0, 1]), "Tf": Members([0.1, 0.001])}, r"pid: Tf must exceed"),
        ({"Tf": math.nan}, r"pid: Tf must be a number"),
        ({"method": "euler"}, r"pid: method must be one of forward_euler, backward_euler"),
        ({"lower": 1.0, "upper": -1.0}, r"pid: lower 1.0 exceeds upper -1.0"),
        ({"dt": 0.0}, r"pid: dt must be a positive"),
        ({"dt": Members([0.1, 0.2])}, r"pid: dt is a sample period"),
        ({"Kp": [1.0, 2.0]}, r"pid: Kp: expected 1 values, got 2"),
        ({"Ki": math.nan}, r"pid: Ki must be a number"),
        ({"Kd": math.inf}, r"pid: Kd must be finite"),
        ({"width": 0}, r"pid: width must be a positive integer"),
    ],
)
def test_pid_refuses_bad_parameters(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        PID(**kwargs)


def test_a_pi_controller_has_no_derivative_filter_to_check():
    pi = PID(Kp=1.0, Ki=2.0, Kd=0.0, Tf=0.0, dt=1.0)  # Tf = 0 would be refused with Kd ≠ 0
    assert drive(pi, [[(1.0,)]] * 3)[:, 0].tolist() == [1.0, 3.0, 5.0]


# -- integrator -----------------------------------------------------------------------------


def hand_integrator(method, h, u, initial=0.0, lower=-math.inf, upper=math.inf, reset=None):
    """y[k] = clip(y[k−1] + h·(u[k−1] | u[k] | (u[k] + u[k−1])/2)), y[−1] = initial, u[−1] = 0.

    Forward Euler outputs y[k] = the sum through u[k−1]; a reset at k makes the next hit
    of backward Euler or trapezoidal start over as at k = 0 (forward Euler: see below).
    """
    clip = lambda x: min(max(x, lower), upper)
    y_prev, u_prev = initial, 0.0
    ys = []
    for k, uk in enumerate(u):
        if method == "forward_euler":
            y = clip(y_prev + h * u_prev) if k > 0 else initial
        elif method == "backward_euler":
            y = clip(y_prev + h * uk)
        else:
            y = clip(y_prev + h * (uk + u_prev) / 2)
        ys.append(y)
        y_prev, u_prev = y, uk
        if reset is not None and reset[k] > 0.5:
            y_prev, u_prev = initial, 0.0
    return np.array(ys)


def hand_forward_euler(h, u, initial, lower, upper, reset):
    """Forward Euler separately: y[k+1] = initial if reset[k] else clip(y[k] + h·u[k])."""
    y = [initial]
    for k in range(len(u) - 1):
        y.append(initial if reset[k] > 0.5 else min(max(y[-1] + h * u[k], lower), upper))
    return np.array(y)


def test_integrator_ramp_in_each_method():
    u = [[(1.0,)]] * 6
    ramp = lambda method: drive(DiscreteIntegrator(K=2.0, dt=0.1, method=method), u)[:, 0]
    np.testing.assert_allclose(ramp("forward_euler"), 0.2 * np.arange(6), atol=1e-15)
    np.testing.assert_allclose(ramp("backward_euler"), 0.2 * np.arange(1, 7), atol=1e-15)
    np.testing.assert_allclose(ramp("trapezoidal"), 0.2 * np.arange(6) + 0.1, atol=1e-15)
    assert not DiscreteIntegrator(method="forward_euler").has_direct_feedthrough
    assert DiscreteIntegrator(method="trapezoidal", reset=True).feedthrough_map == {
        "y": frozenset({"u"})
    }


@pytest.mark.parametrize("method", ["forward_euler", "backward_euler", "trapezoidal"])
def test_integrator_of_a_sine_with_limits_matches_the_textbook_sums(method):
    T, K = 0.05, 1.5
    u = np.cos(np.arange(200) * T * 2.0) * 2.0
    block = DiscreteIntegrator(K=K, dt=T, method=method, initial=0.2, lower=-0.5, upper=0.8)
    y = drive(block, [[(x,)] for x in u])[:, 0]
    expected = hand_integrator(method, K * T, u, 0.2, -0.5, 0.8)
    np.testing.assert_allclose(y, expected, rtol=1e-12, atol=1e-12)
    assert y.max() == 0.8 and y.min() == -0.5  # it reaches both limits and never passes them
    free = drive(DiscreteIntegrator(K=K, dt=T, method=method, initial=0.2), [[(x,)] for x in u])
    np.testing.assert_allclose(free[:, 0], hand_integrator(method, K * T, u, 0.2), atol=1e-12)
    # The continuous integral 0.2 + 1.5·sin(2t) to the accuracy of each rule, once the
    # first hit's own increment c·h·u[0] (the interval before t = 0) is taken away.
    t = np.arange(200) * T
    c = {"forward_euler": 0.0, "backward_euler": 1.0, "trapezoidal": 0.5}[method]
    error = np.abs(free[:, 0] - c * K * T * u[0] - (0.2 + 1.5 * np.sin(2.0 * t)))
    assert error.max() < (0.16 if method != "trapezoidal" else 0.002)  # O(T) and O(T²)


@pytest.mark.parametrize("method", ["forward_euler", "backward_euler", "trapezoidal"])
def test_integrator_reset_returns_the_state_to_initial(method):
    T = 0.1
    u = np.ones(30)
    reset = np.zeros(30)
    reset[[9, 20, 21]] = 1.0
    block = DiscreteIntegrator(K=1.0, dt=T, method=method, initial=-0.3, upper=0.5, reset=True)
    y = drive(block, [[(a,), (b,)] for a, b in zip(u, reset, strict=True)])[:, 0]
    if method == "forward_euler":
        expected = hand_forward_euler(T, u, -0.3, -math.inf, 0.5, reset)
        assert y[10] == -0.3 and y[21] == -0.3 and y[22] == -0.3
    else:
        expected = hand_integrator(method, T, u, -0.3, upper=0.5, reset=reset)
        first = T if method == "backward_euler" else T / 2
        assert y[10] == pytest.approx(-0.3 + first)  # starts over as at k = 0
    np.testing.assert_allclose(y, expected, rtol=1e-12, atol=1e-12)
    assert y[9] == 0.5  # the output at the reset tick itself is not changed


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"initial": 2.0, "upper": 1.0}, r"integrator: initial 2.0 must be finite and within"),
        ({"lower": 1.0, "upper": 0.0}, r"integrator: lower 1.0 exceeds upper 0.0"),
        ({"method": "rk4"}, r"integrator: method must be one of"),
        ({"reset": "yes"}, r"integrator: reset must be true or false"),
        ({"dt": -0.1}, r"integrator: dt must be a positive"),
        ({"K": [1.0, 2.0, 3.0], "width": 2}, r"integrator: K: expected 2 values, got 3"),
        ({"width": 1.5}, r"integrator: width must be a positive integer"),
        ({"K": Members([1.0, float("inf")])}, r"integrator: K must be finite"),
    ],
)
def test_integrator_refuses_bad_parameters(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        DiscreteIntegrator(**kwargs)


# -- product --------------------------------------------------------------------------------


def test_product_and_quotient():
    assert out(Product("**/", width=2), (2.0, 3.0), (4.0, 5.0), (8.0, 2.0)) == ((1.0, 7.5),)
    assert out(Product("/*"), (4.0,), (3.0,)) == ((0.75,),)
    assert out(Product("/"), (-8.0,)) == ((-0.125,),)
    rng = np.random.default_rng(3)
    a, b, c = rng.uniform(0.5, 2.0, size=(3, 4))
    (y,) = out(Product("*//", width=4), tuple(a), tuple(b), tuple(c))
    np.testing.assert_allclose(y, a / b / c, rtol=1e-15)
    members = out(Product("*/"), (np.array([1.0, 2.0]),), (np.array([4.0, -0.5]),))
    assert members[0][0].tolist() == [0.25, -4.0]


def test_product_division_by_zero_stops_every_engine_at_the_same_tick():
    def diagram():
        d = Diagram()
        d.add("num", Constant(3.0))
        d.add("den", Step(step_time=0.5, initial=2.0, final=0.0))
        d.add("p", Product("*/"))
        d.connect("num.y", "p.u1")
        d.connect("den.y", "p.u2")
        d.record("p.y")
        return d

    for engine in ("interpreted", "python", "compiled"):
        with pytest.raises(BlockFailure, match=r"input u2\[0\] is 0 and divides") as info:
            Simulator(diagram(), base_step=0.1, engine=engine).run(1.0)
        assert info.value.results["p.y"][:, 0].tolist() == [1.5] * 5, engine


@pytest.mark.parametrize("ops", ["", "*+", "x", 3])
def test_product_refuses_bad_ops(ops):
    with pytest.raises(ParameterError, match="product: ops must be a string of \\* and /"):
        Product(ops)


# -- lookup_table ---------------------------------------------------------------------------

BREAKS = [-2.0, -0.5, 0.0, 1.0, 4.0]
VALUES = [3.0, -1.0, 0.5, 0.5, 10.0]


def table(block, u):
    return np.array([out(block, (x,))[0][0] for x in u])


def test_lookup_inside_the_range_and_clipped_matches_numpy_interp():
    u = np.concatenate([np.linspace(-5.0, 7.0, 1001), BREAKS])
    y = table(LookupTable(BREAKS, VALUES), u)
    np.testing.assert_allclose(y, np.interp(u, BREAKS, VALUES), rtol=1e-14, atol=1e-14)
    assert table(LookupTable(BREAKS, VALUES), BREAKS).tolist() == VALUES  # exact at breakpoints


def test_lookup_linear_extrapolation_extends_the_end_segments():
    u = np.linspace(-6.0, 9.0, 301)
    y = table(LookupTable(BREAKS, VALUES, extrapolation="linear"), u)
    below = VALUES[0] + (VALUES[1] - VALUES[0]) / (BREAKS[1] - BREAKS[0]) * (u - BREAKS[0])
    above = VALUES[-1] + (VALUES[-1] - VALUES[-2]) / (BREAKS[-1] - BREAKS[-2]) * (u - BREAKS[-1])
    expected = np.where(u < BREAKS[0], below, np.where(u > BREAKS[-1], above, 0.0))
    inside = (u >= BREAKS[0]) & (u <= BREAKS[-1])
    expected[inside] = np.interp(u[inside], BREAKS, VALUES)
    np.testing.assert_allclose(y, expected, rtol=1e-13, atol=1e-13)


def test_lookup_many_breakpoints_and_members():
    rng = np.random.default_rng(7)
    b = np.cumsum(rng.uniform(0.01, 1.0, size=256))
    v = rng.normal(size=256)
    u = rng.uniform(b[0] - 1, b[-1] + 1, size=50)
    np.testing.assert_allclose(table(LookupTable(b, v), u), np.interp(u, b, v), atol=1e-12)
    block = LookupTable(Members([BREAKS, [0, 1, 2, 3, 4]]), Members([VALUES, [0, 1, 4, 9, 16]]))
    assert block.members == 2
    (y,) = out(block, (np.array([0.5, 2.5]),))
    assert y[0].tolist() == [np.interp(0.5, BREAKS, VALUES), 6.5]


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (([0.0, 0.0], [1.0, 2.0]), {}, r"lookup_table: breakpoints must be strictly increasing"),
        (([0.0, 1.0, 2.0], [1.0, 2.0]), {}, r"lookup_table: values must have one entry per"),
        (([0.0], [1.0]), {}, r"lookup_table: breakpoints must have 2 to 10,000,000 entries, got 1"),
        (([0.0, 1.0], [0.0, 1.0]), {"extrapolation": "hold"}, r"lookup_table: extrapolation"),
        (([0.0, math.inf], [0.0, 1.0]), {}, r"lookup_table: breakpoints and values must be fin"),
        (([[0.0, 1.0]], [0.0, 1.0]), {}, r"lookup_table: breakpoints must be a list of numbers"),
        (
            (Members([[0.0, 1.0], [1.0, 0.5]]), [0.0, 1.0]),
            {},
            r"lookup_table: breakpoints must be strictly increasing",
        ),
    ],
)
def test_lookup_refuses_bad_tables(args, kwargs, message):
    with pytest.raises(ParameterError, match=message):
        LookupTable(*args, **kwargs)


def test_the_docstring_examples():
    pid = PID(Kp=2.0, Ki=1.0, Kd=0.1, Tf=0.02, dt=0.01, lower=-5, upper=5)
    state = pid.initial_state()
    assert pid.output(0.0, state, [(1.0,)]) == ((5.0,),)  # 2 + 0.1/0.02 = 7, limited
    state = pid.update(0.0, state, [(1.0,)])
    assert state[0] == 0.0  # the integral held still at the limit
    assert pid.output(0.0, state, [(1.0,)]) == ((4.5,),)  # the filter decays: 2 + 2.5
    assert pid.update(0.0, state, [(1.0,)])[0] == 0.01  # and the integral moves again
    ramp = drive(DiscreteIntegrator(K=2.0, dt=0.1, upper=0.5), [[(1.0,)]] * 6)[:, 0]
    np.testing.assert_allclose(ramp, [0.0, 0.2, 0.4, 0.5, 0.5, 0.5])
    assert ramp[3] == 0.5
    lookup = LookupTable([0, 1, 2], [0, 10, 15])
    assert table(lookup, [0.5, 1.5, 3.0]).tolist() == [5.0, 12.5, 15.0]
    assert table(LookupTable([0, 1, 2], [0, 10, 15], "linear"), [3.0]).tolist() == [20.0]
