"""The source compiled by numba gives what the Python binding gives, step for step.

One rhs and one crossings function serve every problem (chosen by args[0][0]),
so that the source is compiled once for the module (several seconds). The rhs
writes squares as products: numba's x ** 2 and numpy's float64 ** 2 differ in
the last bit now and then, which the Arenstorf orbit would amplify.
"""

import math

import numpy as np
import pytest

from blocks.engine.solver import (
    CROSSED,
    DOP853,
    DOPRI5,
    REACHED,
    RK4,
    STIFF,
    bind_python,
    exec_solver_source,
)

numba = pytest.importorskip("numba")

OSCILLATOR, BALL, ARENSTORF, VAN_DER_POL = 0.0, 1.0, 2.0, 3.0
MU = 0.012277471
PERIOD = 17.0652165601579625588917206249
ARENSTORF_START = [0.994, 0.0, 0.0, -2.00158510637908252240537862224]


def rhs(t, y, args, out):
    """args[0] = (problem, parameter): the oscillator, a falling ball, Arenstorf, Van der Pol."""
    problem = args[0][0]
    if problem == 0.0:
        out[0] = y[1]
        out[1] = -y[0]
    elif problem == 1.0:
        out[0] = y[1]
        out[1] = -9.81
    elif problem == 2.0:
        mu_earth = 1.0 - MU
        r1 = (y[0] + MU) * (y[0] + MU) + y[1] * y[1]
        r2 = (y[0] - mu_earth) * (y[0] - mu_earth) + y[1] * y[1]
        d1 = r1 * math.sqrt(r1)
        d2 = r2 * math.sqrt(r2)
        out[0] = y[2]
        out[1] = y[3]
        out[2] = y[0] + 2.0 * y[3] - mu_earth * (y[0] + MU) / d1 - MU * (y[0] - mu_earth) / d2
        out[3] = y[1] - 2.0 * y[2] - mu_earth * y[1] / d1 - MU * y[1] / d2
    else:
        mu = args[0][1]
        out[0] = y[1]
        out[1] = mu * (1.0 - y[0] * y[0]) * y[1] - y[0]


def crossings(t, y, args, out):
    """The first state component, for every surface asked for."""
    for i in range(out.shape[0]):
        out[i] = y[0]


@pytest.fixture(scope="module")
def compiled():
    """advance of the source compiled with numba, rhs and crossings compiled beside it."""
    namespace = exec_solver_source(
        {"rhs": numba.njit(rhs), "crossings": numba.njit(crossings), "numba": numba},
        "@numba.njit(cache=False)",
    )
    return namespace["advance"]


@pytest.fixture(scope="module")
def python():
    return bind_python(rhs, crossings).advance


def run(advance, method, problem, y0, t1, parameter=0.0, nz=0, h=0.0, rtol=1e-9, max_step=math.inf):
    y = np.array(y0, dtype=float)
    g = np.full(nz, y[0])
    crossed = np.zeros(nz)
    stats = np.zeros(4, dtype=np.int64)
    args = (np.array([problem, parameter]),)
    band = np.zeros(nz)
    result = advance(
        method, 0.0, t1, y, h, args, rtol, rtol * 1e-3, max_step, g, crossed, stats, 10**6, band
    )
    return result, y, g, crossed, stats


def assert_same(a, b):
    (ra, ya, ga, ca, sa), (rb, yb, gb, cb, sb) = a, b
    assert ra[0] == rb[0]
    assert ra[1] == pytest.approx(rb[1], rel=1e-13, abs=1e-13)
    assert ra[2] == pytest.approx(rb[2], rel=1e-13)
    assert sa.tolist() == sb.tolist()
    assert np.allclose(ya, yb, rtol=1e-13, atol=1e-13)
    assert np.allclose(ga, gb, rtol=1e-13, atol=1e-13)
    assert ca.tolist() == cb.tolist()


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_arenstorf_orbit(compiled, python, method):
    a = run(compiled, method, ARENSTORF, ARENSTORF_START, PERIOD)
    b = run(python, method, ARENSTORF, ARENSTORF_START, PERIOD)
    assert a[0][0] == REACHED
    assert_same(a, b)


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
def test_oscillator_crossing(compiled, python, method):
    h = 0.01 if method == RK4 else 0.0
    a = run(compiled, method, OSCILLATOR, [1.0, 0.0], 6.0, nz=2, h=h)
    b = run(python, method, OSCILLATOR, [1.0, 0.0], 6.0, nz=2, h=h)
    assert a[0][0] == CROSSED and abs(a[0][1] - math.pi / 2) < 1e-9
    assert a[3].tolist() == [-1.0, -1.0]
    assert_same(a, b)


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_stiff_van_der_pol(compiled, python, method):
    a = run(compiled, method, VAN_DER_POL, [2.0, 0.0], 3000.0, parameter=1000.0, rtol=1e-6)
    b = run(python, method, VAN_DER_POL, [2.0, 0.0], 3000.0, parameter=1000.0, rtol=1e-6)
    assert a[0][0] == STIFF
    assert_same(a, b)


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
def test_bouncing_ball(compiled, python, method):
    """Restarted at each crossing with v -> -0.8 v; impacts at the analytic times, no others."""
    impacts = {}
    for name, advance in (("compiled", compiled), ("python", python)):
        y = np.array([1.0, 0.0])
        g = np.array([1.0])
        band = np.zeros(1)
        crossed = np.zeros(1)
        stats = np.zeros(4, dtype=np.int64)
        args = (np.array([BALL, 0.0]),)
        t, h = 0.0, (0.01 if method == RK4 else 0.0)
        times = []
        while True:
            status, t, h_next = advance(
                method, t, 3.0, y, h, args, 1e-8, 1e-10, 0.05, g, crossed, stats, 10**5, band
            )
            if status != CROSSED:
                break
            assert crossed[0] == -1.0 and g[0] == 0.0 and band[0] > 0.0
            times.append(t)
            y[1] = -0.8 * y[1]
            h = h if method == RK4 else h_next
        assert status == REACHED
        impacts[name] = (np.array(times), stats.copy())
    first = math.sqrt(2.0 / 9.81)
    speeds = math.sqrt(2.0 * 9.81) * 0.8 ** np.arange(1, len(impacts["python"][0]))
    expected = first + np.concatenate([[0.0], np.cumsum(2.0 * speeds / 9.81)])
    assert len(expected) >= 6
    assert np.max(np.abs(impacts["compiled"][0] - expected)) < 1e-9
    assert np.allclose(impacts["compiled"][0], impacts["python"][0], rtol=0, atol=1e-13)
    assert impacts["compiled"][1].tolist() == impacts["python"][1].tolist()
