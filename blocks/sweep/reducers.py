"""A sweep's metrics reduced as the run goes: per member a few numbers, updated block by block.

A metric (:mod:`blocks.sweep.metrics`) reduces signals over time. Most of its
reductions need only a small state per member, updated by each block of rows
as the run hands them on: ``max``/``min`` the extreme so far, ``final`` the
last row, ``mean``/``rms`` a sum and a count, ``integral`` a sum and the last
row, ``first_time`` whether and when, and of the time-domain specifications
``overshoot``/``undershoot`` the window's first and last rows and the extremes
of y − y0, ``peak``/``peak_time`` the largest \\|y\\| and its first time,
``steady_state_error`` the last rows, ``iae``/``ise``/``itae`` a sum. Such a
metric is *online* (:class:`OnlineMetric`): its run keeps no signal.

A metric is *stored* (it keeps the signals it reads, every row, and
:func:`~blocks.sweep.metrics.evaluate_metric` reduces them at the end) when a
reduction needs the whole signal before it can judge a row: ``rise_time`` and
``settling_time`` compare each row with the window's final value, and a
reduction of an expression holding another reduction (``max(x - final(x))``)
needs a second pass. :func:`stored_reason` says which, and why.

Online values equal the stored path's bit for bit, except those that sum rows
(``mean``, ``rms``, ``integral``, ``iae``, ``ise``, ``itae``): numpy sums all
the rows pairwise, here each block is summed pairwise and the blocks'
sums are added with compensation (Neumaier), so the two differ by rounding
only, within 1e-13 times the sum of the terms' magnitudes
(``tests/sweep/test_reducers.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, TypeGuard

import numpy as np

from blocks.expressions import Expression
from blocks.expressions.nodes import Call, Node, Var, children, with_children
from blocks.sweep.metrics import ARITIES, ELEMENTWISE, TIME, WINDOWED, one_per_member

#: Reductions that need the window's final value before they can judge a row, and why.
_WHOLE_SIGNAL = {
    "rise_time": "rise_time() compares each row with the window's final value",
    "settling_time": "settling_time() looks for the last row outside the band around the "
    "window's final value",
}


def is_reduction(node: Node) -> TypeGuard[Call]:
    """Whether ``node`` reduces over time (``max(x)``, not the elementwise ``max(a, b)``)."""
    return (
        isinstance(node, Call)
        and node.function in ARITIES
        and (node.function not in ("max", "min") or len(node.args) == 1)
    )


def stored_reason(expression: Expression) -> str | None:
    """Why the metric ``expression`` cannot reduce online (None: it can)."""
    for node in _reductions_in(expression.tree):
        if node.function in _WHOLE_SIGNAL:
            return _WHOLE_SIGNAL[node.function]
        if any(_reductions_in(arg) for arg in node.args):
            return f"{node.function}() reduces an expression holding another reduction"
    return None


def _reductions_in(node: Node) -> list[Call]:
    """The outermost reductions in ``node``."""
    if is_reduction(node):
        return [node]
    return [found for child in children(node) for found in _reductions_in(child)]


class OnlineMetric:
    """A metric reduced as the run goes: :meth:`update` with each block of rows, then
    :meth:`value`.

    ``expression`` is a parsed metric that reduces online (:func:`stored_reason`
    is None) and that evaluates (:func:`~blocks.sweep.metrics.evaluate_metric`
    on any rows of the signals' widths raises nothing); ``columns`` maps each
    signal reference's text (``arm.F[0]``) to its column in the rows;
    ``parameters`` gives each name's value as the metric sees it (a float, or a
    column of one value per member: :func:`~blocks.sweep.metrics.per_member`).
    """

    def __init__(
        self,
        expression: Expression,
        columns: Mapping[str, int],
        parameters: Mapping[str, Any],
        members: int,
    ) -> None:
        self.expression = expression
        self.members = members
        self._columns = dict(columns)
        self._parameters = dict(parameters)
        self._reducers: list[_Reducer] = []
        self._outer = self._replace(expression.tree)

    def _replace(self, node: Node) -> Node:
        """``node`` with each reduction made a reducer and replaced by its value's name."""
        if is_reduction(node):
            self._reducers.append(self._reducer(node))
            return Var(f"reduced#{len(self._reducers) - 1}")
        return with_children(node, tuple(self._replace(child) for child in children(node)))

    def _reducer(self, node: Call) -> _Reducer:
        spec = WINDOWED.get(node.function)
        leading = node.args[: spec.signals] if spec is not None else node.args
        fixed = [self._fixed(a) for a in node.args[len(leading) :]]
        window = (fixed[0], fixed[1]) if fixed else None
        reducer = REDUCERS[node.function](self.members)
        reducer.signals = [Expression(a) for a in leading]
        reducer.window = window
        return reducer

    def _fixed(self, node: Node) -> Any:
        """A window bound (s): a number, or a column of one per member."""
        value = Expression(node).evaluate(
            self._parameters, functions=ELEMENTWISE, numpy_errors="ignore"
        )
        array = np.asarray(value, dtype=float)
        return float(array) if array.ndim == 0 else array.reshape(-1, 1)

    def update(self, t: np.ndarray, rows: np.ndarray) -> None:
        """Take the rows at times ``t`` (s, shape (T,)): ``rows`` is members x T x columns."""
        env = dict(self._parameters)
        env[TIME] = t[None, :]
        for text, column in self._columns.items():
            env[text] = rows[:, :, column]
        shape = (self.members, len(t))
        with np.errstate(all="ignore"):  # as the stored path: NaN or inf where arithmetic fails
            for reducer in self._reducers:
                values = [
                    np.broadcast_to(
                        np.asarray(s.evaluate(env, functions=ELEMENTWISE, numpy_errors="ignore")),
                        shape,
                    ).astype(float, copy=False)
                    for s in reducer.signals
                ]
                reducer.update(t, _inside(t, reducer.window, shape), values)

    def value(self) -> np.ndarray:
        """The metric's value per member (shape ``(members,)``) from the rows taken so far."""
        env = dict(self._parameters)
        with np.errstate(all="ignore"):
            env |= {f"reduced#{i}": r.value()[:, None] for i, r in enumerate(self._reducers)}
        text = self.expression.text
        value = Expression(self._outer, text).evaluate(
            env, functions=ELEMENTWISE, numpy_errors="ignore"
        )
        return one_per_member(value, self.expression, self.members)


def _inside(t: np.ndarray, window: tuple[Any, Any] | None, shape: tuple[int, int]) -> np.ndarray:
    """The rows of each member inside ``window`` (t0 <= t <= t1), shape members x T."""
    if window is None:
        return np.ones(shape, dtype=bool)
    lo, hi = window
    return np.broadcast_to((t[None, :] >= lo) & (t[None, :] <= hi), shape)


# -- the reducers: a state per member, and the value it gives -----------------------------


class _Reducer:
    """One reduction's state over the members; ``update(t, inside, values)`` with each block
    (``values``: each signal argument, members x T; ``inside``: the window's rows)."""

    signals: list[Expression]
    window: tuple[Any, Any] | None

    def __init__(self, members: int) -> None:
        self.members = members

    def update(self, t: np.ndarray, inside: np.ndarray, values: list[np.ndarray]) -> None:
        raise NotImplementedError

    def value(self) -> np.ndarray:
        """One value per member (shape ``(members,)``)."""
        raise NotImplementedError

    def nan(self) -> np.ndarray:
        return np.full(self.members, np.nan)


class _Extreme(_Reducer):
    """``max(x)``, ``min(x)``: the extreme over all rows (NaN as soon as one row is)."""

    reduce: Callable[..., np.ndarray]
    pair: Callable[..., np.ndarray]

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.found: np.ndarray | None = None

    def update(self, t, inside, values):
        block = self.reduce(values[0], axis=1)
        self.found = block if self.found is None else self.pair(self.found, block)

    def value(self):
        return self.nan() if self.found is None else self.found


class _Max(_Extreme):
    reduce, pair = staticmethod(np.max), staticmethod(np.maximum)


class _Min(_Extreme):
    reduce, pair = staticmethod(np.min), staticmethod(np.minimum)


class _Final(_Reducer):
    """``final(x)``: the last row."""

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.last = self.nan()

    def update(self, t, inside, values):
        self.last = values[0][:, -1].copy()

    def value(self):
        return self.last


class _Sum:
    """A running sum per member of the blocks' sums, compensated (Neumaier)."""

    def __init__(self, members: int) -> None:
        self.total = np.zeros(members)
        self.error = np.zeros(members)

    def add(self, block: np.ndarray) -> None:
        total = self.total + block
        bigger = np.abs(self.total) >= np.abs(block)
        self.error += np.where(bigger, (self.total - total) + block, (block - total) + self.total)
        self.total = total

    def value(self) -> np.ndarray:
        return np.where(np.isfinite(self.total), self.total + self.error, self.total)


class _Mean(_Reducer):
    """``mean(x, t0, t1)``: the sum of the rows in the window over their count."""

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.sum = _Sum(members)
        self.count = np.zeros(members, dtype=np.int64)

    def of(self, x: np.ndarray) -> np.ndarray:
        return x

    def update(self, t, inside, values):
        self.count += inside.sum(axis=1)
        self.sum.add(np.where(inside, self.of(values[0]), 0.0).sum(axis=1))

    def value(self):
        return np.where(self.count > 0, self.sum.value() / np.maximum(self.count, 1), np.nan)


class _Rms(_Mean):
    """``rms(x, t0, t1)``: the root of the mean of x**2."""

    def of(self, x):
        return x**2

    def value(self):
        return np.sqrt(super().value())


class _Trapezoids(_Reducer):
    """The trapezoidal integral over the intervals whose two rows are in the window; NaN for a
    window with no row. Each block is joined to the last row of the one before."""

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.sum = _Sum(members)
        self.any = np.zeros(members, dtype=bool)
        self.last: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # t, inside, y

    def integrand(self, t: np.ndarray, inside: np.ndarray, y: np.ndarray) -> np.ndarray:
        return y

    def update(self, t, inside, values):
        y = self.integrand(t, inside, values[0])
        self.any |= inside.any(axis=1)
        joined = (t, inside, y)
        if self.last is not None:
            joined = tuple(
                np.concatenate([before, now], axis=-1)
                for before, now in zip(self.last, joined, strict=True)
            )
        self.last = (t[-1:], inside[:, -1:], y[:, -1:])
        tt, ins, yy = joined
        both = ins[:, :-1] & ins[:, 1:]
        areas = 0.5 * (yy[:, :-1] + yy[:, 1:]) * np.diff(tt)[None, :]
        self.sum.add(np.where(both, areas, 0.0).sum(axis=1))

    def value(self):
        return np.where(self.any, self.sum.value(), np.nan)


class _Integral(_Trapezoids):
    """``integral(x, t0, t1)``."""


class _FirstTime(_Reducer):
    """``first_time(c, t0, t1)``: the time of the first row in the window where c holds."""

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.found = np.zeros(members, dtype=bool)
        self.time = self.nan()

    def update(self, t, inside, values):
        holds = (values[0] != 0) & inside
        anywhere = holds.any(axis=1)
        new = anywhere & ~self.found
        self.time[new] = t[np.argmax(holds[new], axis=1)]
        self.found |= anywhere

    def value(self):
        return np.where(self.found, self.time, np.nan)


class _Window(_Reducer):
    """What the time-domain specifications measure from: per member the window's first row
    (its time t0 and value y0) and last (yf), as :mod:`blocks.expressions.time_specs`."""

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.any = np.zeros(members, dtype=bool)
        self.t0 = np.zeros(members)
        self.initial = self.nan()
        self.final = self.nan()
        #: The members with rows in the window in the last block, and the index of their last.
        self.last_index: tuple[np.ndarray, np.ndarray] = (np.zeros(0, int), np.zeros(0, int))

    def take(self, t: np.ndarray, inside: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Note the block's first and last rows in the window; y − y0 for every row."""
        anywhere = inside.any(axis=1)
        new = np.flatnonzero(anywhere & ~self.any)
        first = np.argmax(inside[new], axis=1)
        self.t0[new] = t[first]
        self.initial[new] = y[new, first]
        some = np.flatnonzero(anywhere)
        last = inside.shape[1] - 1 - np.argmax(inside[some, ::-1], axis=1)
        self.final[some] = y[some, last]
        self.any |= anywhere
        self.last_index = (some, last)
        return y - self.initial[:, None]

    @property
    def step(self) -> np.ndarray:
        return self.final - self.initial

    def result(self, value: np.ndarray, valid: np.ndarray) -> np.ndarray:
        return np.where(valid, value, np.nan).astype(float)

    @property
    def steps(self) -> np.ndarray:
        """The members whose window holds a step (the specifications are NaN for the others)."""
        step = self.step
        return self.any & (step != 0) & np.isfinite(step)


class _Excursion(_Window):
    """The extremes of y − y0 over the window, from which ``overshoot`` and ``undershoot``
    take the one the step's sign asks for (max of s (y − y0) is max(y − y0) for s = 1,
    −min(y − y0) for s = −1: the same numbers)."""

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.high = np.full(members, -np.inf)
        self.low = np.full(members, np.inf)

    def update(self, t, inside, values):
        shifted = self.take(t, inside, values[0])
        self.high = np.maximum(self.high, np.max(np.where(inside, shifted, -np.inf), axis=1))
        self.low = np.minimum(self.low, np.min(np.where(inside, shifted, np.inf), axis=1))


class _Overshoot(_Excursion):
    """``overshoot(y, t0, t1)``, as :func:`blocks.expressions.time_specs.overshoot`."""

    def value(self):
        step = self.step
        sign = np.sign(step)
        peak = np.where(sign > 0, self.high, np.where(sign < 0, -self.low, np.nan))
        excess = np.abs(peak) - np.abs(step)
        value = np.where(excess > 0, np.abs(100.0 * excess / step), 0.0)
        return self.result(value, self.steps)


class _Undershoot(_Excursion):
    """``undershoot(y, t0, t1)``, as :func:`blocks.expressions.time_specs.undershoot`."""

    def value(self):
        step = self.step
        sign = np.sign(step)
        lowest = np.where(sign > 0, self.low, np.where(sign < 0, self.high, np.nan))
        value = np.where(sign * lowest < 0, -100.0 * lowest / step, 0.0)
        return self.result(value, self.steps)


class _Peak(_Window):
    """``peak(y, t0, t1)`` and ``peak_time``: the largest \\|y\\| in the window and the time of
    its first row (a NaN counts as the largest, as numpy's argmax takes it)."""

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.peak = np.full(members, -np.inf)
        self.time = np.zeros(members)

    def update(self, t, inside, values):
        self.take(t, inside, values[0])
        magnitude = np.where(inside, np.abs(values[0]), -np.inf)
        index = np.argmax(magnitude, axis=1)
        block = magnitude[np.arange(self.members), index]
        higher = (block > self.peak) | (np.isnan(block) & ~np.isnan(self.peak))
        self.peak = np.where(higher, block, self.peak)
        self.time = np.where(higher, t[index], self.time)

    def value(self):
        return self.result(self.peak, self.any)


class _PeakTime(_Peak):
    def value(self):
        return self.result(self.time - self.t0, self.any)


class _SteadyStateError(_Window):
    """``steady_state_error(y, r, t0, t1)``: r − y at the window's last row."""

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.reference = self.nan()

    def update(self, t, inside, values):
        self.take(t, inside, values[0])
        some, last = self.last_index
        self.reference[some] = values[1][some, last]

    def value(self):
        return self.result(self.reference - self.final, self.any)


class _ErrorIntegral(_Trapezoids):
    """``iae``, ``ise``, ``itae``: ∫ of(e) dt, weighted by t − t0 for ``itae``."""

    of: Callable[[np.ndarray], np.ndarray] = staticmethod(np.abs)
    weighted = False

    def __init__(self, members: int) -> None:
        super().__init__(members)
        self.window_start = _Window(members)

    def integrand(self, t, inside, y):
        self.window_start.take(t, inside, y)
        values = self.of(y)
        if self.weighted:
            values = values * (t[None, :] - self.window_start.t0[:, None])
        return values


class _Iae(_ErrorIntegral):
    pass


class _Ise(_ErrorIntegral):
    of = staticmethod(np.square)


class _Itae(_ErrorIntegral):
    weighted = True


#: The reducer of each reduction that reduces online, by name.
REDUCERS: dict[str, type[_Reducer]] = {
    "max": _Max,
    "min": _Min,
    "final": _Final,
    "mean": _Mean,
    "rms": _Rms,
    "integral": _Integral,
    "first_time": _FirstTime,
    "overshoot": _Overshoot,
    "undershoot": _Undershoot,
    "peak": _Peak,
    "peak_time": _PeakTime,
    "steady_state_error": _SteadyStateError,
    "iae": _Iae,
    "ise": _Ise,
    "itae": _Itae,
}
