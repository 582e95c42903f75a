"""Moving average of the last n samples: y[k] = (u[k] + ... + u[k−n+1]) / n."""

from __future__ import annotations

from typing import Any

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.library.checks import check_count, finite_vector, optional_period
from blocks.library.integrator import check_width
from blocks.library.registry import register

#: The most samples averaged: the state keeps (n − 1) × width components, 8 bytes each, and
#: every hit adds n per component.
MAX_SAMPLES = 10_000_000


@register("moving_average")
class MovingAverage(Block):
    """The mean of the last n inputs, y[k] = (1/n) Σ_{i=0}^{n−1} u[k−i], per component.

    Inputs before the first hit count as ``initial`` (u[j] = initial for j < 0), so the
    average starts from it. The sum is taken afresh at each hit, newest first,
    ((u[k] + u[k−1]) + u[k−2]) + ... (``ops.total``; no running sum, which would
    accumulate rounding: y is the direct sum's bits at every hit, in every engine); the
    state holds the last n − 1 inputs, one array of the compiled program
    (``array_state``), so a window of 100,000 samples compiles as fast as one of 4 and a
    hit costs n additions per component. y depends on u directly. It is the FIR filter
    with n taps of 1/n (``scipy.signal.lfilter(ones(n)/n, 1, u)`` with ``initial`` 0, to
    rounding: lfilter multiplies each tap before it adds).

    Parameters
    ----------
    samples
        n, the number of samples averaged: 1 to 10,000,000 (1 passes u through).
    initial
        The inputs assumed before the first hit (units of u): scalar or one per component
        (may be ``Members``).
    dt
        Sample period, s; None averages over base steps.
    width
        Width of u and y.

    Example: ``MovingAverage(samples=4)`` fed 4, 8, 4, 8, ... outputs 1, 3, 4, 6, 6, ...
    """

    array_state = True  # the state is one array of the compiled program

    def __init__(
        self, samples: int = 4, initial: Any = 0.0, dt: float | None = None, width: int = 1
    ) -> None:
        self.samples = samples
        self.initial = initial
        self.dt = dt
        self.width = width
        name = "moving_average"
        n = check_width(name, width)
        check_count(name, "samples", samples, 1, MAX_SAMPLES)
        self._x0 = finite_vector(name, "initial", initial, n) * (samples - 1)
        super().__init__(inputs={"u": n}, outputs={"y": n}, sample_time=optional_period(name, dt))

    @property
    def members(self) -> int | None:
        return count_members(self.initial)

    def initial_state(self) -> tuple:
        return self._x0  # u[k−1] (all components), u[k−2], ..., u[k−n+1]

    def output(self, t, state, inputs):
        w, n = self.width, self.samples
        if n == 1:
            return (tuple(u / n for u in inputs[0]),)
        window = ops.array(state)  # u[k−1] (all components), u[k−2], ...
        return (tuple(ops.total(window[j::w], start=u) / n for j, u in enumerate(inputs[0])),)

    def update(self, t, state, inputs):
        if self.samples == 1:
            return state
        if self.samples == 2:
            return tuple(inputs[0])
        return ops.shift(state, inputs[0])
