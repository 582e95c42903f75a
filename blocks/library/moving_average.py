"""Moving average of the last n samples: y[k] = (u[k] + ... + u[k−n+1]) / n."""

from __future__ import annotations

from typing import Any

from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.library.checks import check_count, finite_vector, optional_period
from blocks.library.integrator import check_width
from blocks.library.registry import register

#: The most samples averaged: each is an addition per component and hit in the tick program,
#: and a state component (on the 2-core development machine numba compiles 32 samples in
#: about 7 s, 128 in 14 s, 256 in 100 s).
MAX_SAMPLES = 128


@register("moving_average")
class MovingAverage(Block):
    """The mean of the last n inputs, y[k] = (1/n) Σ_{i=0}^{n−1} u[k−i], per component.

    Inputs before the first hit count as ``initial`` (u[j] = initial for j < 0), so the
    average starts from it. The sum is taken afresh at each hit, newest first,
    u[k] + u[k−1] + ... (no running sum, which would accumulate rounding); the state
    holds the last n − 1 inputs. y depends on u directly. It is the FIR filter with n
    taps of 1/n (``scipy.signal.lfilter(ones(n)/n, 1, u)`` with ``initial`` 0).

    Parameters
    ----------
    samples
        n, the number of samples averaged: 1 to 128 (1 passes u through).
    initial
        The inputs assumed before the first hit (units of u): scalar or one per component
        (may be ``Members``).
    dt
        Sample period, s; None averages over base steps.
    width
        Width of u and y.

    Example: ``MovingAverage(samples=4)`` fed 4, 8, 4, 8, ... outputs 1, 3, 4, 6, 6, ...
    """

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
        values = []
        for j, u in enumerate(inputs[0]):
            total = u
            for i in range(n - 1):
                total = total + state[i * w + j]
            values.append(total / n)
        return (tuple(values),)

    def update(self, t, state, inputs):
        if self.samples == 1:
            return state
        return (*inputs[0], *state[: -self.width])
