"""Closed-loop poles of Figure 1's sampled loop: free motion, contact, the paper's literal sign."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blocks.analysis import linearize_loop
from blocks.analysis.linearize import RELATIVE_STEP, run_state_at
from tests.figure1.build import SCENARIO, figure1

K, KE, M = SCENARIO["K"], SCENARIO["ke"], SCENARIO["M"]


@pytest.fixture(scope="module")
def contact():
    """The compliant run at t = 8 s (in contact since about 5.05 s) and its linearization."""
    sim, state = run_state_at(figure1(), at=8.0)
    return state, linearize_loop(sim, state=state)


def test_free_motion_loop_is_stable_and_keeps_the_filter_poles():
    lin = linearize_loop(figure1(), at=2.0)
    assert lin.dt == pytest.approx(0.001)
    assert len(lin.names) == 12  # arm 4, impedance 4, lambda filter 2, theta_hat 2
    assert lin.unstable() == []
    assert lin.nonsmooth == []
    # Off the wall F = 0 whatever the state: nothing feeds the impedance filter back, so its
    # double pole at -5 per axis is a closed-loop pole exactly.
    near_five = [m for m in lin.modes() if abs(m.s + 5.0) < 1e-3]
    assert len(near_five) == 4


def test_contact_loop_is_stable_with_the_wall_impedance_mode(contact):
    _, lin = contact
    assert lin.unstable() == []
    # With x tracking x0 = xd + xa, the wall closes the outer loop on axis 1:
    # M s² + (B + be) s + (K + ke) = 0, i.e. s = -10 ± 30.4j (wn = 32.0, zeta = 0.31).
    wn = math.sqrt((K + KE) / M)
    zeta = (SCENARIO["B"] + SCENARIO["be"]) / (2 * math.sqrt((K + KE) * M))
    (pair,) = [m for m in lin.modes() if m.s.imag > 1.0]
    assert pair.natural_frequency == pytest.approx(wn, rel=0.01)
    assert pair.damping == pytest.approx(zeta, rel=0.01)


def test_literal_sign_in_contact_has_a_pole_near_plus_31(contact):
    state, _ = contact
    # The paper's literal sign linearized at the same contact state (an operating point).
    lin = linearize_loop(figure1(force_sign="literal"), state=state)
    (bad,) = lin.unstable()
    assert bad.pole.imag == 0 and bad.pole.real > 1.0
    # Driven by -F the outer loop is M s² + (B - be) s + (K - ke) = 0: s = +sqrt((ke - K)/M).
    expected = math.sqrt((KE - K) / M)  # model.md: about +31 1/s
    assert bad.s.real == pytest.approx(expected, rel=0.05)
    assert abs(bad.pole) == pytest.approx(math.exp(bad.s.real * 0.001))


def test_literal_sign_run_just_after_the_touch():
    lin = linearize_loop(figure1(force_sign="literal"), at=5.15)
    (bad,) = lin.unstable()
    assert bad.s.real == pytest.approx(math.sqrt((KE - K) / M), rel=0.05)


def test_poles_do_not_depend_on_the_finite_difference_step(contact):
    state, lin = contact
    sim, _ = run_state_at(figure1(), at=0.0)
    for factor in (0.1, 10.0):
        other = linearize_loop(sim, state=state, relative_step=factor * RELATIVE_STEP)
        # 1e-8 in z is 1e-5 1/s in s: the round-off split of the double pole, no more.
        assert np.max(np.abs(np.sort_complex(other.poles()) - np.sort_complex(lin.poles()))) < 1e-8


def test_contact_compliance_from_the_desired_position(contact):
    # At the wall, x1 settles at (K x1d + ke x1e)/(K + ke): dx1/dx1d = K/(K + ke) at DC;
    # the free axis tracks, dx2/dx2d = 1.
    from blocks.analysis.analysis_point import signal_transfer

    state, _ = contact
    sim, _ = run_state_at(figure1(), at=0.0)
    T = signal_transfer(sim, "trajectory.xd", "arm.x", state=state)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (T.A, T.B, T.C, T.D))
    dc = C @ np.linalg.solve(np.eye(A.shape[0]) - A, B) + D
    assert dc[0, 0] == pytest.approx(K / (K + KE), rel=1e-3)
    assert dc[1, 1] == pytest.approx(1.0, abs=0.01)
