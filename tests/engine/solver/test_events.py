"""Zero crossings located on the dense output: bouncing ball, earliest of two, signs."""

import math

import numpy as np
import pytest

from blocks.engine.solver import CROSSED, DOP853, DOPRI5, REACHED, RK4, bind_python

GRAVITY = 9.81
RESTITUTION = 0.8
DROP_HEIGHT = 1.0


def falling(t, y, args, out):
    """h'' = -g as (h, v)."""
    out[0] = y[1]
    out[1] = -GRAVITY


def height(t, y, args, out):
    """The floor: one surface, the height."""
    out[0] = y[0]


def bounce_times(count):
    """The analytic impact times of a ball dropped from rest."""
    first = math.sqrt(2.0 * DROP_HEIGHT / GRAVITY)
    speed = math.sqrt(2.0 * GRAVITY * DROP_HEIGHT)
    times = [first]
    for _ in range(count - 1):
        speed *= RESTITUTION
        times.append(times[-1] + 2.0 * speed / GRAVITY)
    return times


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
def test_bouncing_ball_impact_times(method):
    """At each crossing v -> -e v, whatever its direction, and advance again from t*.

    Steps are limited to 0.05 s (RK4: 0.01 s): a step spanning a whole flight
    would see the same sign at both ends. At t* the ball lies up to a bracket's
    travel below the floor; the floor is masked there (reference 0, within a band
    wider than that depth), so its climb back through zero is no crossing and
    every crossing reported is an impact.
    """
    solver = bind_python(falling, height)
    y = np.array([DROP_HEIGHT, 0.0])
    g = np.array([DROP_HEIGHT])
    band = np.zeros(1)
    crossed = np.zeros(1)
    stats = np.zeros(4, dtype=np.int64)
    t, h, t_final = 0.0, (0.01 if method == RK4 else 0.0), 3.0
    impacts = []
    while True:
        status, t, h_next = solver.advance(
            method, t, t_final, y, h, None, 1e-8, 1e-10, 0.05, g, crossed, stats, 10**5, band
        )
        if status != CROSSED:
            break
        assert crossed[0] == -1.0 and y[0] <= 0.0 and y[1] < 0.0
        assert g[0] == 0.0 and band[0] > -y[0]  # masked: the ball is within the band
        assert band[0] < 1e-9  # a bracket's travel: 1e-12 s at under 5 m/s, twice
        impacts.append(t)
        y[1] = -RESTITUTION * y[1]
        if method != RK4:
            h = h_next
    assert (status, t) == (REACHED, t_final)
    assert band[0] == 0.0 and g[0] == y[0] > 0.0  # the ball left the band: g is h again
    expected = [t for t in bounce_times(40) if t < t_final]
    assert len(impacts) == len(expected) >= 6
    errors = np.abs(np.array(impacts) - expected)
    assert np.max(errors) <= 1e-9, errors


def test_a_masked_surface_takes_its_sign_outside_its_band():
    """take_references: within the band the reference is 0; outside, the value, band cleared."""
    take_references = bind_python(falling, height).functions["take_references"]
    g = np.array([-1e-12, 3e-12, -5.0, 0.0])
    band = np.array([2e-12, 2e-12, 0.0, 0.0])
    take_references(g, band)
    assert g.tolist() == [0.0, 3e-12, -5.0, 0.0]
    assert band.tolist() == [2e-12, 0.0, 0.0, 0.0]


def test_a_masked_surface_does_not_cross_inside_its_band():
    """A surface 1e-13 below zero and rising, masked with a band of 1e-9: no crossing at 1e-13,
    then a crossing where it comes back down, at t = 2 (y = 1 - (1 - t)^2... shifted)."""

    def rise_and_fall(t, y, args, out):
        out[0] = 1.0 - t  # y = t - t²/2 - 1e-13: up through 0 at once, down through it near 2

    solver = bind_python(rise_and_fall, height)
    y = np.array([-1e-13])
    g = np.array([0.0])
    band = np.array([1e-9])
    crossed = np.zeros(1)
    stats = np.zeros(4, dtype=np.int64)
    status, t, _ = solver.advance(
        DOPRI5, 0.0, 3.0, y, 0.0, None, 1e-10, 1e-12, 0.1, g, crossed, stats, 1000, band
    )
    assert status == CROSSED and crossed[0] == -1.0
    assert abs(t - (1.0 + math.sqrt(1.0 - 2e-13))) <= 1e-9
    unmasked = bind_python(rise_and_fall, height)
    y, g = np.array([-1e-13]), np.array([-1e-13])
    status, t, _ = unmasked.advance(
        DOPRI5, 0.0, 3.0, y, 0.0, None, 1e-10, 1e-12, 0.1, g, crossed, stats, 1000
    )
    assert status == CROSSED and crossed[0] == 1.0 and t < 1e-9  # the re-fire the band stops


def straight_line(t, y, args, out):
    """y' = 1, y(0) = 0: y = t."""
    out[0] = 1.0


def levels(t, y, args, out):
    """Surfaces y - 0.35 (up at 0.35), 0.5 - y (down at 0.5), y - 0.3 (up at 0.3)."""
    out[0] = y[0] - 0.35
    out[1] = 0.5 - y[0]
    out[2] = y[0] - 0.3


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
def test_earliest_of_several_in_one_step_comes_first_with_its_sign(method):
    """One step of 1 s covers three crossings; they come out in time order."""
    solver = bind_python(straight_line, levels)
    y = np.array([0.0])
    g = np.empty(3)
    levels(0.0, y, None, g)
    crossed = np.zeros(3)
    stats = np.zeros(4, dtype=np.int64)
    t = 0.0
    found = []
    while True:
        status, t, _ = solver.advance(
            method, t, 1.0, y, 1.0, None, 1e-8, 1e-10, math.inf, g, crossed, stats, 100
        )
        if status != CROSSED:
            break
        found.append((t, crossed.tolist(), g.copy()))
    assert status == REACHED
    assert stats[0] <= 4  # one step to each crossing, then the rest
    assert [c for _, c, _ in found] == [[0, 0, 1], [1, 0, 0], [0, -1, 0]]
    for (t_star, flags, g_star), expected in zip(found, [0.3, 0.35, 0.5], strict=True):
        assert abs(t_star - expected) <= 1e-12
        levels(t_star, np.array([t_star]), None, expected_g := np.empty(3))
        crossed_now = np.array(flags) != 0.0
        assert np.all(g_star[crossed_now] == 0.0)  # just crossed: masked
        assert np.allclose(g_star[~crossed_now], expected_g[~crossed_now], atol=1e-15)


def test_surfaces_crossing_together_are_all_reported():
    def two_at_once(t, y, args, out):
        out[0] = y[0] - 0.4
        out[1] = 0.4 - y[0]

    solver = bind_python(straight_line, two_at_once)
    y = np.array([0.0])
    g = np.array([-0.4, 0.4])
    crossed = np.zeros(2)
    stats = np.zeros(4, dtype=np.int64)
    status, t, _ = solver.advance(
        DOPRI5, 0.0, 1.0, y, 1.0, None, 1e-8, 1e-10, 1.0, g, crossed, stats, 100
    )
    assert status == CROSSED and abs(t - 0.4) <= 1e-12
    assert crossed.tolist() == [1.0, -1.0]


def test_zero_reference_takes_the_sign_of_the_next_value():
    """Starting on a surface is no crossing; leaving it and coming back through is."""

    def there_and_back(t, y, args, out):
        out[0] = 1.0 - t  # y' = 1 - t: y rises from 0, back to 0 at t = 2

    solver = bind_python(there_and_back, height)
    y = np.array([0.0])
    g = np.array([0.0])
    crossed = np.zeros(1)
    stats = np.zeros(4, dtype=np.int64)
    status, t, _ = solver.advance(
        DOPRI5, 0.0, 3.0, y, 0.0, None, 1e-10, 1e-12, 0.1, g, crossed, stats, 1000
    )
    assert status == CROSSED and crossed[0] == -1.0
    assert abs(t - 2.0) <= 1e-9


@pytest.mark.parametrize("method", [RK4, DOPRI5, DOP853])
def test_oscillator_zero_located_on_the_dense_output(method):
    """x = cos t crosses zero downward at π/2 and upward at 3π/2, mid-step."""
    solver = bind_python(
        lambda t, y, a, out: (out.__setitem__(0, y[1]), out.__setitem__(1, -y[0])),
        height,
    )
    y = np.array([1.0, 0.0])
    g = np.array([1.0])
    crossed = np.zeros(1)
    stats = np.zeros(4, dtype=np.int64)
    h = 0.01 if method == RK4 else 0.0
    status, t, h_next = solver.advance(
        method, 0.0, 6.0, y, h, None, 1e-10, 1e-12, math.inf, g, crossed, stats, 10**5
    )
    assert status == CROSSED and crossed[0] == -1.0
    assert abs(t - math.pi / 2) <= 1e-9
    assert y[0] <= 0.0 and abs(y[0]) < 1e-9 and g[0] == 0.0  # masked just past the root
    status, t, _ = solver.advance(
        method,
        t,
        6.0,
        y,
        h if method == RK4 else h_next,
        None,
        1e-10,
        1e-12,
        math.inf,
        g,
        crossed,
        stats,
        10**5,
    )
    assert status == CROSSED and crossed[0] == 1.0
    assert abs(t - 1.5 * math.pi) <= 1e-9


def test_no_surfaces_means_no_crossings_calls():
    def never(t, y, args, out):
        raise AssertionError("crossings called with nz = 0")

    solver = bind_python(falling, never)
    y = np.array([1.0, 0.0])
    stats = np.zeros(4, dtype=np.int64)
    empty = np.zeros(0)
    status, _, _ = solver.advance(
        DOP853, 0.0, 1.0, y, 0.0, None, 1e-8, 1e-10, math.inf, empty, empty, stats, 100
    )
    assert status == REACHED and stats[3] == 0
