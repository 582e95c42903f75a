"""The points of a long curve that a figure can show: its envelope over narrow columns of time.

A PNG of a run is 960 pixels wide, so a signal of 10^8 samples puts some 10^5
of them on each pixel column; matplotlib would still keep and stroke every one,
at several times the memory of the samples themselves (80 million samples, 5.4
GB and two minutes). A line through time is drawn the same through fewer
points: cut the time axis into :data:`COLUMNS` equal columns and keep, of each,
its first and last sample and those where it is least and greatest (the M4
aggregation of Jugel et al., VLDB 2014), and its first NaN, so a gap stays a
gap. Every point kept is a sample of the curve, in time order; the
columns are several to a pixel, so the line covers the same pixels.

A curve against another signal (an x-y plot) has no time order to cut by; it
keeps every k-th sample, at most :data:`MAX_POINTS` of them.
"""

from __future__ import annotations

import numpy as np

#: Columns the time axis is cut into: four per pixel of a figure 8 in wide at 120 dpi.
COLUMNS = 4000

#: Longest curve drawn as it is; a longer one is drawn through its envelope (or every k-th
#: sample, against another signal). Below this, a figure is exactly what it always was.
MAX_POINTS = 100_000


def drawn_points(x: np.ndarray, y: np.ndarray, *, time: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` as few as a figure needs: unchanged up to :data:`MAX_POINTS` samples.

    ``time`` says ``x`` is the time (ascending): the envelope over :data:`COLUMNS`
    columns of it is kept; otherwise every k-th sample.
    """
    n = len(y)
    if n <= MAX_POINTS:
        return x, y
    if not time:
        step = -(-n // MAX_POINTS)
        return x[::step], y[::step]
    keep = envelope_indices(x, y, COLUMNS)
    return x[keep], y[keep]


def envelope_indices(t: np.ndarray, y: np.ndarray, columns: int) -> np.ndarray:
    """The indices, ascending, of the samples that draw ``y`` over ``t`` cut into ``columns``.

    Of each column of time: its first and last sample and its least and greatest
    (where a column holds a NaN: its first NaN, and its least and greatest finite
    samples).
    """
    if not len(t):
        return np.zeros(0, dtype=np.intp)
    edges = np.linspace(t[0], t[-1], columns + 1) if np.isfinite(t[[0, -1]]).all() else None
    bounds = (
        np.searchsorted(t, edges[1:-1], side="left")
        if edges is not None
        else np.linspace(0, len(t), columns + 1)[1:-1].astype(np.intp)
    )
    starts = np.concatenate(([0], bounds))
    stops = np.concatenate((bounds, [len(t)]))
    keep: list[int] = []
    for start, stop in zip(starts.tolist(), stops.tolist(), strict=True):
        if stop <= start:
            continue
        part = y[start:stop]
        low, high = int(part.argmin()), int(part.argmax())  # a NaN is both, where it is first
        keep += (start, stop - 1, start + low, start + high)
        if np.isnan(part[low]):
            finite = np.isfinite(part)
            if finite.any():
                keep.append(start + int(np.argmin(np.where(finite, part, np.inf))))
                keep.append(start + int(np.argmax(np.where(finite, part, -np.inf))))
    return np.unique(np.asarray(keep, dtype=np.intp))
