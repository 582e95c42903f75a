"""Sampling with scipy.linalg alone gives python-control's bits, and what the math says.

``blocks.library.sampling`` replaces ``control.sample_system`` in a run (python-control
costs about two seconds of CPU to import): the matrices must be the same bits on every
system, so that a run gives the same numbers as before, and they must be the zero-order
hold, triangle hold and Tustin transform the names promise (checked against closed forms,
which python-control does not enter).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks.errors import ParameterError
from blocks.library import ImpedanceFilter, LambdaFilter
from blocks.library.sampling import METHODS, sample


def random_systems(count: int, seed: int):
    """State spaces of 1-8 states, 1-3 inputs and outputs, time scales from 1e-2 to 1e3 s⁻¹."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n, m, p = (int(v) for v in rng.integers(1, (9, 4, 4)))
        A = rng.normal(size=(n, n)) * 10 ** rng.uniform(-2, 3)
        B = rng.normal(size=(n, m))
        C = rng.normal(size=(p, n))
        D = rng.normal(size=(p, m)) if rng.random() < 0.5 else np.zeros((p, m))
        yield A, B, C, D, float(10 ** rng.uniform(-4, -0.5))


@pytest.mark.parametrize("method", METHODS)
def test_the_matrices_are_python_controls_bits_on_many_systems(method):
    for A, B, C, D, dt in random_systems(150, seed=METHODS.index(method)):
        theirs = control.sample_system(control.ss(A, B, C, D), dt, method=method)
        ours = sample(A, B, C, D, dt, method)
        refs = (theirs.A, theirs.B, theirs.C, theirs.D)
        for name, mine, ref in zip("ABCD", ours, map(np.asarray, refs), strict=True):
            assert mine.shape == ref.shape, (method, name)
            assert np.array_equal(mine, ref), (method, name, np.max(np.abs(mine - ref)))


def test_zero_order_hold_of_a_first_order_lag_is_its_closed_form():
    # ẋ = −λx + bu, u held: x[k+1] = e^{−λdt} x[k] + (1 − e^{−λdt}) b/λ u[k].
    lam, b, dt = 15.0, 2.0, 1e-3
    Ad, Bd, Cd, Dd = sample([[-lam]], [[b]], [[1.0]], [[0.5]], dt, "zoh")
    assert Ad[0, 0] == pytest.approx(math.exp(-lam * dt), rel=1e-15)
    assert Bd[0, 0] == pytest.approx(-math.expm1(-lam * dt) * b / lam, rel=1e-13)
    assert (Cd[0, 0], Dd[0, 0]) == (1.0, 0.5)


def test_zero_order_hold_of_a_double_integrator_is_its_closed_form():
    dt = 0.01
    Ad, Bd, _, _ = sample([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]], dt)
    assert np.allclose(Ad, [[1.0, dt], [0.0, 1.0]], rtol=0, atol=1e-16)
    assert np.allclose(Bd, [[dt**2 / 2], [dt]], rtol=1e-14, atol=0)


def test_triangle_hold_of_an_integrator_is_the_trapezoid_with_feedthrough():
    # ẋ = u with u linear between samples: x[k+1] = x[k] + dt (u[k] + u[k+1]) / 2, which
    # in state-space form (the state x − dt/2·u) is Ad = 1, Bd = dt, Dd = d + c·dt/2.
    dt, c, d = 0.02, 3.0, 0.25
    Ad, Bd, Cd, Dd = sample([[0.0]], [[1.0]], [[c]], [[d]], dt, "foh")
    assert Ad[0, 0] == 1.0
    assert Bd[0, 0] == pytest.approx(dt, rel=1e-15)
    assert Cd[0, 0] == c
    assert Dd[0, 0] == pytest.approx(d + c * dt / 2, rel=1e-15)


def test_tustin_of_a_first_order_lag_is_the_bilinear_map_of_its_pole():
    # s = (2/dt)(z − 1)/(z + 1) maps the pole −λ to z = (1 − λdt/2) / (1 + λdt/2).
    lam, dt = 40.0, 5e-3
    Ad, Bd, Cd, Dd = sample([[-lam]], [[lam]], [[1.0]], [[0.0]], dt, "tustin")
    assert Ad[0, 0] == pytest.approx((1 - lam * dt / 2) / (1 + lam * dt / 2), rel=1e-15)
    # unit DC gain is kept: Cd (1 − Ad)⁻¹ Bd + Dd = 1
    assert Cd[0, 0] * Bd[0, 0] / (1 - Ad[0, 0]) + Dd[0, 0] == pytest.approx(1.0, rel=1e-13)


def test_an_unknown_method_is_refused_by_name():
    with pytest.raises(ParameterError, match="'euler'"):
        sample([[0.0]], [[1.0]], [[1.0]], [[0.0]], 0.1, "euler")


@pytest.mark.parametrize("method", METHODS)
def test_the_figure1_filters_run_python_controls_sampled_matrices(method):
    """What runs (``matrices``, sampled without python-control) is ``discrete_system``."""
    for block in (
        ImpedanceFilter(M=[[2.0, 0.3], [0.3, 1.0]], B=7.0, K=30.0, dt=1e-3, method=method),
        LambdaFilter(Kp=30.0, Kv=[[15.0, 1.0], [1.0, 12.0]], lam=15.0, dt=1e-3, method=method),
    ):
        sampled = control.sample_system(block.system, block.dt, method=method)
        refs = (sampled.A, sampled.B, sampled.C, sampled.D)
        for mine, ref in zip(block.matrices, refs, strict=True):
            assert np.array_equal(mine, np.asarray(ref))
        d = block.discrete_system
        for mine, ref in zip(block.matrices, (d.A, d.B, d.C, d.D), strict=True):
            assert np.array_equal(mine, np.asarray(ref))
