"""A long curve is drawn through its envelope: the same extremes in every column of time.

Checked against the definition (each column's first, last, least and greatest samples, from
the samples themselves) and against matplotlib drawing every sample.
"""

from __future__ import annotations

import numpy as np
import pytest

from blocks.curve_envelope import COLUMNS, MAX_POINTS, drawn_points, envelope_indices


def columns_of(t: np.ndarray, columns: int) -> np.ndarray:
    """The column of time each sample falls in, computed independently (by division)."""
    width = (t[-1] - t[0]) / columns
    return np.minimum(((t - t[0]) / width).astype(int), columns - 1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_column_keeps_its_first_last_least_and_greatest_samples(seed):
    rng = np.random.default_rng(seed)
    n, columns = 50_000, 300
    t = np.sort(rng.uniform(0, 7, n))  # uneven steps: columns hold different counts
    y = np.cumsum(rng.standard_normal(n))
    keep = envelope_indices(t, y, columns)
    assert np.all(np.diff(keep) > 0)  # samples of the curve, in time order, once each
    of_sample, of_kept = columns_of(t, columns), columns_of(t[keep], columns)
    for c in np.unique(of_sample):
        mine = y[of_sample == c]
        kept = y[keep][of_kept == c]
        assert kept[0] == mine[0] and kept[-1] == mine[-1]
        assert kept.min() == mine.min() and kept.max() == mine.max()
    assert len(keep) <= 4 * columns


def test_a_gap_of_nan_stays_a_gap_and_the_finite_extremes_stay():
    t = np.linspace(0, 1, 10_000)
    y = np.sin(40 * t)
    y[5000:5003] = np.nan
    keep = envelope_indices(t, y, 100)
    assert 5000 in keep  # the first NaN of its column
    assert np.isnan(y[keep]).sum() >= 1
    finite = y[keep][np.isfinite(y[keep])]
    assert finite.max() == np.nanmax(y) and finite.min() == np.nanmin(y)


def test_short_curves_are_drawn_as_they_are_and_long_x_y_curves_every_kth():
    t = np.arange(MAX_POINTS, dtype=float)
    y = np.cos(t)
    x_drawn, y_drawn = drawn_points(t, y, time=True)
    assert x_drawn is t and y_drawn is y
    n = 3 * MAX_POINTS + 1
    x, y = np.arange(n, dtype=float), np.arange(n, dtype=float) * 2
    x_drawn, y_drawn = drawn_points(x, y, time=False)
    assert len(x_drawn) <= MAX_POINTS and np.array_equal(x_drawn, x[::4])
    x_drawn, _ = drawn_points(x, y, time=True)
    assert len(x_drawn) <= 4 * COLUMNS


def test_the_figure_looks_the_same_as_with_every_sample():
    """Drawn by matplotlib both ways: the pixels that differ differ by antialiasing only."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def pixels(x, y) -> np.ndarray:
        figure = Figure(figsize=(8, 3), dpi=120)
        FigureCanvasAgg(figure)
        figure.subplots().plot(x, y, linewidth=1.3)
        figure.canvas.draw()
        return np.asarray(figure.canvas.buffer_rgba())[..., :3].astype(int)

    rng = np.random.default_rng(1)
    t = np.linspace(0, 10, 300_000)
    y = np.sin(t) + 0.3 * rng.standard_normal(len(t))
    x_drawn, y_drawn = drawn_points(t, y, time=True)
    assert len(x_drawn) < len(t) / 10
    difference = np.abs(pixels(t, y) - pixels(x_drawn, y_drawn)).max(axis=-1)
    assert (difference > 64).mean() < 1e-3  # measured: 1.6e-4 (and 0.5% differ at all)
