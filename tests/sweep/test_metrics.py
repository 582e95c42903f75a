"""Metrics: expressions over a run's signals, one number per member, against hand values."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks.engine.members import Members
from blocks.expressions import ExpressionError, time_specs
from blocks.sweep.chunk import run_chunk
from blocks.sweep.metrics import evaluate_metric, evaluate_metrics, parse_metric
from blocks.sweep.plan import plan_sweep

from .helpers import BLOWUP, closed_form, lag, single_run_metrics

T = np.linspace(0.0, 1.0, 11)
#: Two members of one signal of width 2: member 0 is (t, -t), member 1 is (2t, 1 - t).
ROWS = np.stack([np.stack([T, -T], axis=1), np.stack([2 * T, 1 - T], axis=1)])


def values(text, parameters=None):
    return evaluate_metric(parse_metric(text), {"s.y": ROWS}, T, parameters or {}, 2)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("max(abs(s.y[1]))", [1.0, 1.0]),
        ("min(s.y[1])", [-1.0, 0.0]),
        ("final(s.y[0])", [1.0, 2.0]),
        ("mean(s.y[0])", [0.5, 1.0]),
        ("mean(s.y[0], 0.5, 1)", [0.75, 1.5]),
        ("integral(s.y[0])", [0.5, 1.0]),
        ("integral(s.y[0], 0, 0.5)", [0.125, 0.25]),
        ("rms(s.y[0], 0, 0.2)", [np.sqrt((0 + 0.01 + 0.04) / 3), 2 * np.sqrt(0.05 / 3)]),
        ("first_time(s.y[0] >= 0.55)", [0.6, 0.3]),
        ("first_time(s.y[0] >= 5)", [np.nan, np.nan]),
        ("first_time(s.y[0] > 0, 0.5, 1)", [0.5, 0.5]),
        ("max(s.y[0] if t <= 0.5 else 0)", [0.5, 1.0]),
        ("max(final(s.y[0]), 1.5)", [1.5, 2.0]),
        ("final(s.y[0]) * k", [2.0, 4.0]),
        ("final(s.y[0]) * m", [1.0, 6.0]),
        ("final(s.y[0]) / (final(s.y[1]) - 0)", [-1.0, np.inf]),
        ("k + 1", [3.0, 3.0]),
    ],
)
def test_reductions_by_hand(text, expected):
    got = values(text, {"k": 2.0, "m": Members([1.0, 3.0])})
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_a_metric_that_fails_is_reported_and_the_others_kept():
    found, failed = evaluate_metrics(
        {"good": "final(s.y[0])", "bad": "final(s.y[0]) * nope"}, {"s.y": ROWS}, T, {}, 2
    )
    np.testing.assert_array_equal(found["good"], [1.0, 2.0])
    assert np.isnan(found["bad"]).all() and "undefined name 'nope'" in failed["bad"]


def test_a_whole_port_of_width_two_needs_a_component():
    with pytest.raises(ExpressionError, match=r"write one component, s.y\[i\]"):
        values("max(s.y)")


def test_metrics_of_a_run_equal_the_closed_form():
    plan = plan_sweep(BLOWUP, sets=["a={values: [0.5, 0.9, -0.5]}"], engine="interpreted")
    result = run_chunk(plan.tasks[0])
    assert result.errors == [None, None, None]
    for i, a in enumerate([0.5, 0.9, -0.5]):
        t, y = closed_form(a, 51, 0.01)
        area = np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
        assert result.metrics["last"][i] == pytest.approx(y[-1], rel=1e-12)
        assert result.metrics["peak"][i] == pytest.approx(np.abs(y).max(), rel=1e-12)
        assert result.metrics["area"][i] == pytest.approx(area, rel=1e-12)
        assert result.metrics["half"][i] == pytest.approx(t[np.argmax(y >= 1)], rel=1e-12)
        np.testing.assert_allclose(result.signals["delay.y"][i, :, 0], y, rtol=1e-12)


# -- time-domain specifications: against control.step_info and closed forms ---------------------

STEP_INFO = {  # our metric -> step_info's key
    "rise_time": "RiseTime",
    "settling_time": "SettlingTime",
    "overshoot": "Overshoot",
    "undershoot": "Undershoot",
    "peak": "Peak",
    "peak_time": "PeakTime",
}
LTI_CASES = {
    "first order": control.tf([2.0], [0.5, 1.0]),
    "second order, zeta 0.3": control.tf([16.0], [1.0, 2.4, 16.0]),
    "non-minimum phase": control.tf([-1.0, 1.0], [1.0, 1.0, 1.0]),
    "negative gain, third order": control.tf([-3.0], [1.0, 3.0, 3.0, 1.0]),
    "discrete zoh, zeta 0.3": control.c2d(control.tf([16.0], [1.0, 2.4, 16.0]), 0.02),
    "discrete, non-minimum phase": control.c2d(control.tf([-1.0, 1.0], [1.0, 1.0, 1.0]), 0.05),
    "discrete, two poles": control.tf([0.1, 0.05], [1.0, -1.5, 0.6], 0.1),
}


def step_data(system, horizon: float = 60.0):
    """A unit step response of ``system`` from rest: times and outputs."""
    dt = system.dt if control.isdtime(system, strict=True) else 0.005
    t = np.arange(0.0, horizon + dt / 2, dt)
    response = control.step_response(system, t)
    return np.asarray(response.time), np.asarray(np.squeeze(response.outputs), dtype=float)


@pytest.mark.parametrize("case", LTI_CASES)
def test_the_step_specifications_are_those_of_control_step_info(case):
    system = LTI_CASES[case]
    t, y = step_data(system)
    info = control.step_info(y, t)  # the data form: the final value is the last sample
    for name, key in STEP_INFO.items():
        assert getattr(time_specs, name)(t, y) == info[key], name  # the same floats
    # The system form takes the DC gain as the final value: the response has settled to it.
    by_system = control.step_info(system, t)
    dt = t[1] - t[0]
    for name in ("rise_time", "settling_time", "peak_time"):
        assert abs(getattr(time_specs, name)(t, y) - by_system[STEP_INFO[name]]) <= dt + 1e-12
    for name in ("overshoot", "undershoot", "peak"):
        assert getattr(time_specs, name)(t, y) == pytest.approx(
            by_system[STEP_INFO[name]], rel=1e-9, abs=1e-9
        )


def test_first_order_closed_forms():
    tau, dt = 0.4, 1e-4
    t = np.arange(0.0, 12.0, dt)
    y = 1.0 - np.exp(-t / tau)
    assert time_specs.rise_time(t, y) == pytest.approx(tau * math.log(9.0), abs=dt)
    assert time_specs.settling_time(t, y) == pytest.approx(tau * math.log(50.0), abs=dt)
    assert time_specs.settling_time(t, y, None, 0.05) == pytest.approx(tau * math.log(20.0), abs=dt)
    assert time_specs.rise_time(t, y, None, 0.05, 0.95) == pytest.approx(
        tau * math.log(19.0), abs=dt
    )
    assert time_specs.overshoot(t, y) == 0.0 and time_specs.undershoot(t, y) == 0.0
    e = 1.0 - y
    assert time_specs.iae(t, e) == pytest.approx(tau, rel=1e-6)
    assert time_specs.ise(t, e) == pytest.approx(tau / 2, rel=1e-6)
    assert time_specs.itae(t, e) == pytest.approx(tau**2, rel=1e-6)
    assert time_specs.steady_state_error(t, y, 1.0) == pytest.approx(
        math.exp(-12.0 / tau), abs=1e-12
    )


def test_second_order_closed_forms():
    from scipy.optimize import brentq

    wn, zeta, dt = 3.0, 0.25, 1e-4
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)

    def response(t):
        return 1.0 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2)

    t = np.arange(0.0, 20.0, dt)
    y = response(t)
    y[-1] = 1.0  # the final value exactly (the envelope is 3e-7 there)
    overshoot = 100.0 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert time_specs.overshoot(t, y) == pytest.approx(overshoot, rel=1e-6)
    assert time_specs.peak(t, y) == pytest.approx(1.0 + overshoot / 100, rel=1e-8)
    assert time_specs.peak_time(t, y) == pytest.approx(math.pi / wd, abs=dt)
    t10 = brentq(lambda s: response(s) - 0.1, 0.0, math.pi / wd)
    t90 = brentq(lambda s: response(s) - 0.9, 0.0, math.pi / wd)
    assert time_specs.rise_time(t, y) == pytest.approx(t90 - t10, abs=2 * dt)
    # Settled: after the last time |y - 1| = 0.02, found on the grid and refined by brentq.
    out = np.flatnonzero(np.abs(y - 1.0) >= 0.02)
    last = brentq(lambda s: abs(response(s) - 1.0) - 0.02, t[out[-1]], t[out[-1] + 1])
    assert time_specs.settling_time(t, y) == pytest.approx(last, abs=dt)


def test_a_windowed_step_is_measured_from_its_first_value_and_time():
    # From rest at 0.5, a step of +1 at t = 2 through a lag of 0.3 s; a first member, and a
    # second member the mirror image (a step of -2 from 1), windowed from the step on.
    tau, dt = 0.3, 1e-3
    t = np.arange(0.0, 8.0, dt)
    rising = np.where(t < 2.0, 0.0, 1.0 - np.exp(-(t - 2.0) / tau))
    y = np.stack([0.5 + rising, 1.0 - 2.0 * rising])
    window = (2.0, 8.0)
    np.testing.assert_allclose(time_specs.rise_time(t, y, window), tau * math.log(9), atol=dt)
    np.testing.assert_allclose(time_specs.settling_time(t, y, window), tau * math.log(50), atol=dt)
    np.testing.assert_allclose(time_specs.peak_time(t, y, window), [6.0 - dt, 0.0], atol=1e-9)
    np.testing.assert_allclose(time_specs.iae(t, y - y[:, -1:], window), [tau, 2 * tau], rtol=1e-4)
    # Without the window, member 0's step is measured from 0.5 at t = 0: rise from t = 2.
    assert time_specs.rise_time(t, y[0]) == pytest.approx(tau * math.log(9), abs=dt)
    assert time_specs.settling_time(t, y[0]) == pytest.approx(2.0 + tau * math.log(50), abs=dt)
    empty = time_specs.overshoot(t, y, (20.0, 30.0))
    assert np.isnan(empty).all()
    assert np.isnan(time_specs.rise_time(t, np.ones_like(t)))  # no step at all


def test_the_specifications_as_metrics_per_member_and_windowed_by_a_parameter():
    tau, dt = 0.2, 1e-3
    t = np.arange(0.0, 4.0, dt)
    y = np.stack([1.0 - np.exp(-t / tau), 2.0 * (1.0 - np.exp(-t / (2 * tau)))])
    signals = {"p.y": y[:, :, None]}
    got = evaluate_metric(parse_metric("rise_time(p.y)"), signals, t, {}, 2)
    np.testing.assert_allclose(got, [tau * math.log(9), 2 * tau * math.log(9)], atol=dt)
    text = "settling_time(p.y, 0, t_end, band)"
    got = evaluate_metric(parse_metric(text), signals, t, {"t_end": 4.0, "band": 0.05}, 2)
    np.testing.assert_allclose(got, [tau * math.log(20), 2 * tau * math.log(20)], atol=dt)
    got = evaluate_metric(parse_metric("steady_state_error(p.y, r)"), signals, t, {"r": 2.0}, 2)
    np.testing.assert_allclose(got, 2.0 - y[:, -1], rtol=1e-12)
    # A swept window end: each member its own window.
    windows = Members([1.0, 2.0])
    got = evaluate_metric(parse_metric("iae(p.y, 0, t1)"), signals, t, {"t1": windows}, 2)
    expected = [time_specs.iae(t, y[0], (0, 1.0)), time_specs.iae(t, y[1], (0, 2.0))]
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    got = evaluate_metric(parse_metric("ise(p.y[0] - 1, 0.5, 4)"), signals, t, {}, 2)
    np.testing.assert_allclose(
        got, [time_specs.ise(t, y[0] - 1, (0.5, 4.0)), time_specs.ise(t, y[1] - 1, (0.5, 4.0))]
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("rise_time(s.y[0], 0)", r"rise_time\(\) takes a signal, .* 1, 3, 4 or 5 arguments, got 2"),
        ("overshoot(s.y[0], 0, 1, 2)", r"overshoot\(\) takes .* 1 or 3 arguments, got 4"),
        (
            "settling_time(s.y[0], 0, 1, 1.5)",
            r"band is a fraction of the step, above 0 and below 1",
        ),
        ("rise_time(s.y[0], 0, 1, 0.9, 0.1)", r"low \(0.9\) must be below high \(0.1\)"),
        ("steady_state_error(s.y[0])", r"takes at least 2 arguments"),
        (
            "settling_time(s.y[0], 0, 1, s.y[1])",
            r"the option 'band' of settling_time\(\) is a number",
        ),
        (
            "iae(s.y[0], t, 1)",
            r"the window of iae\(\) is two times in s \(numbers or parameters\), not t",
        ),
    ],
)
def test_a_specification_written_wrong_is_refused_at_parse(text, message):
    with pytest.raises(ExpressionError, match=message):
        parse_metric(text)


def test_an_option_out_of_range_from_a_parameter_is_the_metric_s_message():
    found, failed = evaluate_metrics(
        {"ts": "settling_time(s.y[0], 0, 1, band)"}, {"s.y": ROWS}, T, {"band": 2.0}, 2
    )
    assert np.isnan(found["ts"]).all()
    assert "settling_time(): band is a fraction of the step" in failed["ts"]


def test_the_specifications_in_a_sweep_equal_them_on_each_member_s_run(tmp_path):
    metrics = {
        "tr": "rise_time(state.y, 0.1, 8)",
        "ts": "settling_time(state.y, 0.1, 8, 0.05)",
        "iae": "iae(reference.y - state.y)",
        "ess": "steady_state_error(state.y, reference.y)",
        "os": "overshoot(state.y, 0.1, 8)",
    }
    path = tmp_path / "lag.yaml"
    path.write_text(lag(0.001, 8.0, "record: [state.y, reference.y]\n"))
    plan = plan_sweep(
        path, sets={"k": "{values: [2.0, 5.0]}", "r": "0.3"}, metrics=metrics, engine="interpreted"
    )
    result = run_chunk(plan.tasks[0])
    assert result.errors == [None, None]
    for i, k in enumerate([2.0, 5.0]):
        alone, _ = single_run_metrics(path, {"k": str(k), "r": "0.3"}, metrics)
        for name in metrics:
            assert result.metrics[name][i] == pytest.approx(alone[name], rel=1e-12, abs=1e-15)
        # The unsaturated lag y = r (1 - exp(-k (t - 0.1))): its rise time is ln 9 / k.
        assert alone["tr"] == pytest.approx(math.log(9.0) / k, abs=2e-3)
        assert alone["ts"] == pytest.approx(math.log(20.0) / k, abs=2e-3)
        assert alone["os"] == 0.0
        assert alone["iae"] == pytest.approx(0.3 / k, rel=5e-3)
