"""Step and rhs-evaluation counts against scipy's solve_ivp on the Arenstorf orbit.

scipy's RK45 is the same Dormand–Prince pair with the same controller, so its
counts should match closely; its DOP853 uses clamp factors [0.2, 10] where ours
uses Hairer's [0.333, 6], so the counts only need to be comparable.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blocks.engine.solver import DOP853, DOPRI5, REACHED, bind_python

MU = 0.012277471
MU_EARTH = 1.0 - MU
PERIOD = 17.0652165601579625588917206249
START = np.array([0.994, 0.0, 0.0, -2.00158510637908252240537862224])


def arenstorf(t, y, args, out):
    """The restricted three-body problem (Hairer, Nørsett & Wanner I, II.0)."""
    x, z, vx, vz = y[0], y[1], y[2], y[3]
    d1 = ((x + MU) ** 2 + z**2) ** 1.5
    d2 = ((x - MU_EARTH) ** 2 + z**2) ** 1.5
    out[0] = vx
    out[1] = vz
    out[2] = x + 2.0 * vz - MU_EARTH * (x + MU) / d1 - MU * (x - MU_EARTH) / d2
    out[3] = z - 2.0 * vx - MU_EARTH * z / d1 - MU * z / d2


def no_surfaces(t, y, args, out):
    """No zero-crossing surfaces."""


def scipy_rhs(t, y):
    out = np.empty(4)
    arenstorf(t, y, None, out)
    return out


@pytest.fixture(scope="module")
def reference():
    """The state after one period, from scipy's DOP853 at rtol = atol = 1e-13."""
    solution = solve_ivp(scipy_rhs, (0.0, PERIOD), START, method="DOP853", rtol=1e-13, atol=1e-13)
    return solution.y[:, -1]


@pytest.mark.parametrize(("method", "name"), [(DOPRI5, "RK45"), (DOP853, "DOP853")])
@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_counts_and_solution_match_scipy(method, name, rtol, reference):
    atol = rtol * 1e-3
    y = START.copy()
    stats = np.zeros(4, dtype=np.int64)
    empty = np.zeros(0)
    status, t_end, _ = bind_python(arenstorf, no_surfaces).advance(
        method, 0.0, PERIOD, y, 0.0, None, rtol, atol, math.inf, empty, empty, stats, 10**6
    )
    assert (status, t_end) == (REACHED, PERIOD)
    theirs = solve_ivp(scipy_rhs, (0.0, PERIOD), START, method=name, rtol=rtol, atol=atol)
    their_steps = len(theirs.t) - 1
    assert 1 / 1.5 < stats[0] / their_steps < 1.5
    assert 1 / 1.5 < stats[2] / theirs.nfev < 1.5
    if method == DOPRI5:
        # The same pair, controller and starting step: the same steps, the same solution
        # up to rounding (amplified by the orbit's close approaches to the moon).
        assert abs(stats[0] - their_steps) <= 2
        assert np.max(np.abs(y - theirs.y[:, -1])) < 1e-8
    # At least as accurate as scipy (up to a factor 2) after the orbit's close approaches.
    ours = np.max(np.abs(y - reference))
    theirs_error = np.max(np.abs(theirs.y[:, -1] - reference))
    assert ours < 2 * theirs_error + 1e-12
