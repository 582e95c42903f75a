"""Fitting against known answers: a line (ordinary least squares in closed form) and a
first-order loop with noise, its truth inside the fit's own confidence interval."""

from __future__ import annotations

import numpy as np
import pytest

from blocks import Diagram
from blocks.design import DesignError, Sensitivities
from blocks.design.fit import Measured, fit
from blocks.library import Constant, Gain, Ramp, Sum, UnitDelay


def line(offset: float = 0.0, slope: float = 0.0) -> Diagram:
    d = Diagram()
    d.add("c", Constant(offset))
    d.add("r", Ramp(slope=slope))
    d.add("s", Sum("++"))
    d.connect("c.y", "s.u1")
    d.connect("r.y", "s.u2")
    d.record("s.y")
    return d


def test_a_line_is_ordinary_least_squares():
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 2.0, 21)
    data = 1.5 + 0.75 * t + rng.normal(0.0, 0.05, t.size)
    study = Sensitivities(line(), ["c.value", "r.slope"], base_step=0.1, engine="python")
    result = fit(study, 2.0, [Measured("s.y", 0, t, data)], start=[0.0, 0.0])
    X = np.stack([np.ones_like(t), t], axis=1)
    beta, *_ = np.linalg.lstsq(X, data, rcond=None)
    residual = data - X @ beta
    sigma2 = residual @ residual / (t.size - 2)
    covariance = sigma2 * np.linalg.inv(X.T @ X)
    np.testing.assert_allclose(result.values, beta, rtol=1e-9)
    np.testing.assert_allclose(result.covariance, covariance, rtol=1e-6)
    np.testing.assert_allclose(result.standard_errors, np.sqrt(np.diag(covariance)), rtol=1e-6)
    from scipy import stats

    q = stats.t.ppf(0.975, t.size - 2)
    np.testing.assert_allclose(result.interval[:, 1] - result.values, q * result.standard_errors)


def loop(a: float, b: float) -> Diagram:
    """x[k+1] = a·x[k] + b·1: a first-order response to a unit step, x → b/(1 − a)."""
    d = Diagram()
    d.add("u", Constant(1.0))
    d.add("bu", Gain(b))
    d.add("ax", Gain(a))
    d.add("s", Sum("++"))
    d.add("x", UnitDelay(dt=0.05))
    d.connect("u.y", "bu.u")
    d.connect("x.y", "ax.u")
    d.connect("ax.y", "s.u1")
    d.connect("bu.y", "s.u2")
    d.connect("s.y", "x.u")
    d.record("x.y")
    return d


def test_a_noisy_first_order_loop_is_recovered_within_its_interval():
    truth = np.array([0.8, 0.5])
    k = np.arange(101)
    clean = truth[1] * (1 - truth[0] ** k) / (1 - truth[0])
    rng = np.random.default_rng(7)
    data = clean + rng.normal(0.0, 0.02, k.size)
    study = Sensitivities(loop(0.5, 1.0), ["ax.K", "bu.K"], engine="python")
    lines = []
    result = fit(
        study,
        5.0,
        [Measured("x.y", 0, 0.05 * k, data)],
        start=[0.5, 1.0],
        lower=[0.0, 0.0],
        upper=[0.99, 10.0],
        progress=lines.append,
    )
    assert np.all(result.interval[:, 0] < truth) and np.all(truth < result.interval[:, 1])
    assert np.all(result.standard_errors < 0.05 * truth)
    assert result.sigma == pytest.approx(0.02 / np.sqrt(np.mean(data**2)), rel=0.2)
    assert result.cost < result.cost_start
    assert lines[0].startswith("run 1: cost") and "ax.K = 0.5" in lines[0]


def test_noise_free_data_are_recovered_exactly():
    truth = np.array([0.8, 0.5])
    k = np.arange(101)
    clean = truth[1] * (1 - truth[0] ** k) / (1 - truth[0])
    study = Sensitivities(loop(0.5, 1.0), ["ax.K", "bu.K"], engine="python")
    result = fit(study, 5.0, [Measured("x.y", 0, 0.05 * k, clean)], start=[0.5, 1.0])
    np.testing.assert_allclose(result.values, truth, rtol=1e-9)


def test_mistakes():
    study = Sensitivities(line(), ["c.value"], base_step=0.1, engine="python")
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(DesignError, match="beyond the run's 0 to 0.5 s"):
        fit(study, 0.5, [Measured("s.y", 0, t, t)])
    with pytest.raises(DesignError, match="not recorded"):
        fit(study, 1.0, [Measured("c.y", 0, t, t)])
    with pytest.raises(DesignError, match="cannot determine"):
        fit(study, 1.0, [Measured("s.y", 0, t[:1], t[:1])])
    with pytest.raises(DesignError, match="do not increase"):
        fit(study, 1.0, [Measured("s.y", 0, t[::-1], t)])
    with pytest.raises(DesignError, match="outside"):
        fit(study, 1.0, [Measured("s.y", 0, t, t)], start=[5.0], lower=[0.0], upper=[1.0])
