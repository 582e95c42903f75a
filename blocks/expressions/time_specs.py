"""Time-domain specifications of a response: rise and settling time, overshoot, IAE, ...

Plain functions of the rows' times ``t`` (s, shape (rows,)), a response ``y``
(shape (rows,), or (members, rows): one row of values per member), an optional
``window`` (t0, t1) (s: the rows with t0 <= t <= t1; numbers, or one per
member) and their options. Each returns one number per member (a float for a
1-D ``y``), NaN where the window holds no row. The sweep's metrics call them
(:mod:`blocks.sweep.metrics`), and so can an optimizer.

The step-response specifications are python-control's ``step_info``
definitions, applied to the response in the window, measured from its first
value y0 (0 for a response from rest, which is what ``step_info`` assumes) to
its final value yf (the window's last row, as ``step_info`` takes for data),
with times counted from the window's first row (t = 0 without a window):

* ``rise_time``: from the first row where the response has covered ``low`` of
  the step yf − y0 (10 % by default) to the first where it has covered ``high``
  (90 %), s;
* ``settling_time``: until the response stays within ``band`` (2 %) of the
  step around yf: the first row after the last one with |(y − y0)/(yf − y0) − 1|
  >= band, s;
* ``overshoot``: how far the response goes past yf, in % of the step;
* ``undershoot``: how far it first goes the wrong way (below y0 for a rising
  step), in % of the step;
* ``peak`` and ``peak_time``: the largest |y| and the time of its first row
  (``step_info``'s Peak and PeakTime);

Times and values are those of the rows (no interpolation between them, as
``step_info``). A response that does not step (yf = y0, or a non-finite value)
has NaN for all but ``peak`` and ``peak_time``. Besides:

* ``steady_state_error``: r − y at the window's last row (r a reference: a
  number or a signal);
* ``iae``, ``ise``, ``itae``: ∫|e| dt, ∫e² dt and ∫(t − t0)|e| dt by the
  trapezoidal rule over the rows in the window, t0 its first row.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.errors import ParameterError

Window = tuple[Any, Any] | None


def rise_time(
    t: Any, y: Any, window: Window = None, low: Any = 0.1, high: Any = 0.9
) -> np.ndarray | float:
    """Time from ``low`` to ``high`` of the step (fractions, default 10 % and 90 %), s."""
    low, high = _fraction("low", low), _fraction("high", high)
    if np.any(np.asarray(low) >= np.asarray(high)):
        raise ParameterError(f"rise_time: low ({low!r}) must be below high ({high!r})")
    r = _Response(t, y, window)
    covered = r.sign[..., None] * (r.shifted - _column(low) * r.step[..., None])
    first_low = _first(r.inside & (covered >= 0))
    covered = r.sign[..., None] * (r.shifted - _column(high) * r.step[..., None])
    first_high = _first(r.inside & (covered >= 0))
    return r.result(r.t[first_high] - r.t[first_low], r.steps)


def settling_time(t: Any, y: Any, window: Window = None, band: Any = 0.02) -> np.ndarray | float:
    """Time from the window's start until the response stays within ``band`` of the step, s."""
    band = _fraction("band", band, closed=False)
    r = _Response(t, y, window)
    with np.errstate(divide="ignore", invalid="ignore"):
        outside = np.abs(r.shifted / r.step[..., None] - 1) >= _column(band)
    outside &= r.inside
    last = _last(outside)
    settled = np.where(outside.any(axis=-1), last + 1, r.first)
    return r.result(r.t[np.minimum(settled, r.rows - 1)] - r.t0, r.steps)


def overshoot(t: Any, y: Any, window: Window = None) -> np.ndarray | float:
    """How far the response goes past its final value, % of the step (0 if it does not)."""
    r = _Response(t, y, window)
    peak = np.max(np.where(r.inside, r.sign[..., None] * r.shifted, -np.inf), axis=-1)
    excess = np.abs(peak) - np.abs(r.step)
    with np.errstate(divide="ignore", invalid="ignore"):
        value = np.where(excess > 0, np.abs(100.0 * excess / r.step), 0.0)
    return r.result(value, r.steps)


def undershoot(t: Any, y: Any, window: Window = None) -> np.ndarray | float:
    """How far the response first goes the wrong way, % of the step (0 if it does not)."""
    r = _Response(t, y, window)
    lowest = _take(
        r.shifted, np.argmin(np.where(r.inside, r.sign[..., None] * r.shifted, np.inf), -1)
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        value = np.where(r.sign * lowest < 0, -100.0 * lowest / r.step, 0.0)
    return r.result(value, r.steps)


def peak(t: Any, y: Any, window: Window = None) -> np.ndarray | float:
    """The largest |y| in the window."""
    r = _Response(t, y, window)
    return r.result(_take(np.abs(r.y), r.peak_index), r.any)


def peak_time(t: Any, y: Any, window: Window = None) -> np.ndarray | float:
    """The time of the first row of the largest |y|, from the window's start, s."""
    r = _Response(t, y, window)
    return r.result(r.t[r.peak_index] - r.t0, r.any)


def steady_state_error(t: Any, y: Any, reference: Any, window: Window = None) -> np.ndarray | float:
    """r − y at the window's last row (``reference`` a number, or rows like ``y``)."""
    r = _Response(t, y, window)
    reference = np.broadcast_to(np.asarray(reference, dtype=float), r.y.shape)
    return r.result(_take(reference, r.last) - r.final, r.any)


def iae(t: Any, e: Any, window: Window = None) -> np.ndarray | float:
    """∫|e| dt over the window (trapezoidal), in the unit of e times s."""
    return _integral(t, e, window, np.abs)


def ise(t: Any, e: Any, window: Window = None) -> np.ndarray | float:
    """∫e² dt over the window (trapezoidal)."""
    return _integral(t, e, window, np.square)


def itae(t: Any, e: Any, window: Window = None) -> np.ndarray | float:
    """∫(t − t0)|e| dt over the window (trapezoidal), t0 its first row."""
    return _integral(t, e, window, np.abs, weighted=True)


# -- helpers ------------------------------------------------------------------------------


class _Response:
    """A response in its window: first and last rows, y0, yf and the step between them."""

    def __init__(self, t: Any, y: Any, window: Window) -> None:
        self.t = np.asarray(t, dtype=float)
        if self.t.ndim != 1:
            raise ParameterError(f"the times are one row of numbers, got shape {self.t.shape}")
        y = np.asarray(y, dtype=float)
        self.scalar = y.ndim == 1
        self.y = np.atleast_2d(y)
        if self.y.shape[-1] != self.t.size or self.y.ndim != 2:
            raise ParameterError(
                f"a response has one value per row of t ({self.t.size}), got shape {y.shape}"
            )
        self.rows = self.t.size
        self.inside = window_mask(self.t, window, self.y.shape[0])
        self.any = self.inside.any(axis=-1)
        self.first = _first(self.inside)
        self.last = _last(self.inside)
        self.t0 = self.t[self.first] if self.rows else np.zeros(self.y.shape[0])
        self.initial = _take(self.y, self.first)
        self.final = _take(self.y, self.last)
        self.step = self.final - self.initial
        self.sign = np.sign(self.step)
        self.shifted = self.y - self.initial[..., None]
        self.steps = self.any & (self.step != 0) & np.isfinite(self.step)
        self.peak_index = np.argmax(np.where(self.inside, np.abs(self.y), -np.inf), axis=-1)

    def result(self, value: Any, valid: np.ndarray) -> np.ndarray | float:
        out = np.where(valid, value, np.nan).astype(float)
        return float(out[0]) if self.scalar else out


def window_mask(t: np.ndarray, window: Window, members: int) -> np.ndarray:
    """The rows of each member inside ``window`` (t0 <= t <= t1), shape (members, rows)."""
    if window is None:
        return np.ones((members, t.size), dtype=bool)
    lo, hi = (_column(np.asarray(v, dtype=float)) for v in window)
    return np.broadcast_to((t >= lo) & (t <= hi), (members, t.size)).copy()


def _column(value: Any) -> Any:
    """A number as is; one value per member as a column against the rows."""
    array = np.asarray(value, dtype=float)
    return array[..., None] if array.ndim else array


def _fraction(name: str, value: Any, closed: bool = True) -> Any:
    array = np.asarray(value, dtype=float)
    ok = (array >= 0) & (array <= 1) if closed else (array > 0) & (array < 1)
    if not np.all(ok):
        bounds = "between 0 and 1" if closed else "above 0 and below 1"
        raise ParameterError(f"{name} is a fraction of the step, {bounds}: got {value!r}")
    return value


def _first(mask: np.ndarray) -> np.ndarray:
    return np.argmax(mask, axis=-1)


def _last(mask: np.ndarray) -> np.ndarray:
    return mask.shape[-1] - 1 - np.argmax(mask[..., ::-1], axis=-1)


def _take(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    if values.shape[-1] == 0:
        return np.full(values.shape[:-1], np.nan)
    return np.take_along_axis(values, np.asarray(index)[..., None], axis=-1)[..., 0]


def _integral(t: Any, e: Any, window: Window, of: Any, weighted: bool = False):
    r = _Response(t, e, window)
    values = of(r.y)
    if weighted:
        values = values * (r.t[None, :] - r.t0[..., None])
    both = r.inside[:, :-1] & r.inside[:, 1:]
    areas = 0.5 * (values[:, :-1] + values[:, 1:]) * np.diff(r.t)[None, :]
    return r.result(np.where(both, areas, 0.0).sum(axis=-1), r.any)
