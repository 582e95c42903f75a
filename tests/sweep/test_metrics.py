"""Metrics: expressions over a run's signals, one number per member, against hand values."""

from __future__ import annotations

import numpy as np
import pytest

from blocks.engine.members import Members
from blocks.expressions import ExpressionError
from blocks.sweep.chunk import run_chunk
from blocks.sweep.metrics import evaluate_metric, evaluate_metrics, parse_metric
from blocks.sweep.plan import plan_sweep

from .helpers import BLOWUP, closed_form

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
