"""A 2-D state (n, members) in Python: the source's row expressions broadcast over members."""

import math

import numpy as np
import pytest

from blocks.engine.solver import CROSSED, DOP853, DOPRI5, REACHED, RK4, bind_python


def oscillator(t, y, args, out):
    """x'' = -k x as (x, v), k per member (args) or a float."""
    out[0] = y[1]
    out[1] = -args * y[0]


def first_zero(t, y, args, out):
    """The position of the first member (a surface shared by all members)."""
    out[0] = y[0].flat[0]


def run(method, y, args, flatten, t1=5.0, g=None):
    solver = bind_python(oscillator, first_zero, flatten=flatten)
    g = np.zeros(0) if g is None else g
    crossed = np.zeros(g.shape[0])
    stats = np.zeros(4, dtype=np.int64)
    h = 0.05 if method == RK4 else 0.0
    result = solver.advance(
        method, 0.0, t1, y, h, args, 1e-9, 1e-12, math.inf, g, crossed, stats, 10**5
    )
    return result, stats, crossed


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
@pytest.mark.parametrize("flatten", [True, False])
def test_two_identical_members_equal_the_single_run(method, flatten):
    single = np.array([1.0, 0.0])
    single_result, single_stats, _ = run(method, single, 1.0, flatten)
    pair = np.array([[1.0, 1.0], [0.0, 0.0]])
    pair_result, pair_stats, _ = run(method, pair, 1.0, flatten)
    # The RMS over 4 entries rounds differently from the one over 2, by an ulp; the
    # steps and the states agree, h_next (from the error of the cut last step) nearly.
    assert pair_result[:2] == single_result[:2]
    assert pair_result[2] == pytest.approx(single_result[2], rel=1e-6)
    assert pair_stats.tolist() == single_stats.tolist()
    assert np.max(np.abs(pair - single[:, None])) < 1e-14


@pytest.mark.parametrize("method", [DOPRI5, DOP853])
def test_members_share_the_steps_and_each_is_accurate(method):
    k = np.array([1.0, 4.0, 9.0])  # angular frequencies 1, 2, 3
    y = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]])
    (status, t_end, _), _, _ = run(method, y, k, True)
    assert status == REACHED
    omega = np.sqrt(k)
    assert np.max(np.abs(y[0] - np.cos(omega * t_end))) < 1e-7
    assert np.max(np.abs(y[1] + omega * np.sin(omega * t_end))) < 1e-7


@pytest.mark.parametrize("flatten", [True, False])
def test_flattened_and_row_wise_sources_agree(flatten):
    """Flattening only changes how the row loop is split; the numbers match to rounding."""
    k = np.array([1.0, 2.0])
    a = np.array([[1.0, 0.5], [0.0, 0.3]])
    b = a.copy()
    _ra, sa, _ = run(DOP853, a, k, True)
    _rb, sb, _ = run(DOP853, b, k, False)
    assert sa.tolist() == sb.tolist()
    assert np.max(np.abs(a - b)) < 1e-13


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
def test_members_crossing_moves_every_member_to_t_star(method):
    y = np.array([[1.0, 2.0], [0.0, 0.0]])
    (status, t_star, _), _, crossed = run(method, y, 1.0, True, g=np.array([1.0]))
    single = np.array([1.0, 0.0])
    (_, t_single, _), _, _ = run(method, single, 1.0, True, g=np.array([1.0]))
    assert status == CROSSED and crossed[0] == -1.0
    # Both brackets end within 1e-12 s after the same root (their steps differ by ulps).
    assert t_star == pytest.approx(t_single, abs=2e-12)
    assert abs(t_star - math.pi / 2) < (1e-7 if method == RK4 else 1e-9)
    # The joint error norm gives other steps than the single run's: agreement to tolerance.
    assert np.max(np.abs(y[:, 0] - single)) < 1e-8
    assert np.max(np.abs(y[:, 1] - 2.0 * single)) < 2e-8


def test_non_contiguous_state_is_refused():
    y = np.zeros((2, 4))[:, ::2]
    with pytest.raises(ValueError, match="C-contiguous"):
        run(DOPRI5, y, 1.0, True)
