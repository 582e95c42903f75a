"""The order of each dense output, seen through the crossing time it locates.

One accepted step of size h on y' = y, y(0) = 1, with the surface y - exp(θh):
the located time differs from θh by the interpolant's error over the slope,
O(h^4) for RK4's cubic Hermite, O(h^5) for Dormand–Prince's 4th-order and O(h^8)
for DOP853's 7th-order continuous extension, so halving h divides it by about
16, 32 and 256.
"""

import itertools
import math

import numpy as np
import pytest

from blocks.engine.solver import CROSSED, DOP853, DOPRI5, RK4, bind_python

THETA = 0.5


def grow(t, y, args, out):
    out[0] = y[0]


def level(t, y, args, out):
    """y - c, c = args."""
    out[0] = y[0] - args


def crossing_error(method, h):
    solver = bind_python(grow, level)
    y = np.array([1.0])
    c = math.exp(THETA * h)
    g = np.array([1.0 - c])
    crossed = np.zeros(1)
    stats = np.zeros(4, dtype=np.int64)
    # rtol = atol = 1: the step h is accepted as it is.
    status, t_star, _ = solver.advance(method, 0.0, h, y, h, c, 1.0, 1.0, h, g, crossed, stats, 10)
    assert status == CROSSED and stats[:2].tolist() == [1, 0]
    return abs(t_star - THETA * h)


@pytest.mark.parametrize(
    ("method", "steps", "low", "high"),
    [
        (RK4, (0.4, 0.2, 0.1), 14.0, 22.0),
        (DOPRI5, (0.2, 0.1, 0.05), 24.0, 40.0),
        (DOP853, (1.0, 0.5, 0.25), 180.0, 330.0),
    ],
)
def test_dense_output_order(method, steps, low, high):
    errors = [crossing_error(method, h) for h in steps]
    assert min(errors) > 1e-11  # well above the root tolerance
    for coarse, fine in itertools.pairwise(errors):
        assert low < coarse / fine < high, errors
