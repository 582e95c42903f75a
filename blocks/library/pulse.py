"""Pulse and square-wave sources: periodic on/off signals with a duty cycle."""

from __future__ import annotations

import math

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.errors import ParameterError
from blocks.library.checks import finite_number
from blocks.library.integrator import check_width
from blocks.library.registry import register

#: Edges within this fraction of a period of a tick land on that tick.
EDGE_TOLERANCE = 1e-9


def _duty(block: str, duty: float) -> float:
    value = finite_number(block, "duty", duty)
    if not 0.0 < value <= 1.0:
        raise ParameterError(f"{block}: duty must lie in (0, 1], got {duty!r}")
    return value


def _high(cycles, duty: float):
    """Whether ``cycles`` (periods elapsed) is in the first ``duty`` of its period."""
    fraction = cycles - ops.floor(cycles + EDGE_TOLERANCE)  # in [−1e-9, 1)
    return fraction < duty - EDGE_TOLERANCE


def next_edge(t: float, start: float, period: float, duty: float, lowest: float) -> float:
    """The first edge after ``t`` (s) of a wave rising at start + n·period and falling
    duty·period later, for the whole numbers n >= ``lowest`` (math.inf: none left)."""
    n = max(math.floor((t - start) / period), lowest - 1)
    best = math.inf
    for m in (n - 1, n, n + 1, n + 2):  # the edges about t, whatever the rounding of n
        if m < lowest:
            continue
        rise = start + m * period
        for edge in (rise, rise + duty * period):
            if t < edge < best:
                best = edge
    return best


@register("pulse")
class Pulse(Block):
    """A pulse train (Simulink's Pulse Generator, time based): amplitude for duty·period, then 0.

    In every component:

    y(t) = amplitude where t ≥ delay and c(t) < duty, else 0,

    with c(t) = frac((t − delay)/period) the fraction of the current period: each period
    starts high for duty·period seconds. An edge that falls on a tick (to 1e-9 of a
    period) lands on that tick. For continuous blocks it feeds, each edge is a time
    event: the solver ends a step exactly there.

    Parameters
    ----------
    amplitude
        Height of the pulses, in the signal's unit.
    period
        Period, s: positive.
    duty
        Pulse width as a fraction of the period, in (0, 1] (Simulink's percentage / 100).
    delay
        Phase delay, s: the first pulse starts at t = delay (y = 0 before).
    width
        Port width; every component carries the same pulses.

    Example: ``Pulse(amplitude=2.0, period=1.0, duty=0.25, delay=0.5)`` is 2 on
    [0.5, 0.75), [1.5, 1.75), ... and 0 elsewhere.
    """

    def __init__(
        self,
        amplitude: float = 1.0,
        period: float = 1.0,
        duty: float = 0.5,
        delay: float = 0.0,
        width: int = 1,
    ) -> None:
        name = "pulse"
        self.amplitude = finite_number(name, "amplitude", amplitude)
        self.period = finite_number(name, "period", period)
        if self.period <= 0.0:
            raise ParameterError(f"{name}: period must be positive, got {period!r}")
        self.duty = _duty(name, duty)
        self.delay = finite_number(name, "delay", delay)
        self.width = check_width(name, width)
        super().__init__(outputs={"y": width}, feedthrough=False)

    def output(self, t, state, inputs):
        cycles = (t - self.delay) / self.period
        on = (cycles >= -EDGE_TOLERANCE) & _high(cycles, self.duty)
        return ((ops.where(on, self.amplitude, 0.0),) * self.width,)

    @property
    def has_time_events(self) -> bool:
        return True

    def next_time_event(self, t: float) -> float:
        """The next edge after ``t`` (s): a pulse's start or end."""
        return next_edge(t, self.delay, self.period, self.duty, 0)


@register("square")
class Square(Block):
    """A square wave, y = bias ± amplitude, as ``scipy.signal.square(2π f t + phase, duty)``.

    In every component:

    y(t) = bias + amplitude where frac(f t + phase/2π) < duty, else bias − amplitude:

    each period starts high for duty/f seconds, then is low. An
    edge that falls on a tick (to 1e-9 of a period) lands on that tick. For continuous
    blocks it feeds, each edge is a time event: the solver ends a step exactly there.

    Parameters
    ----------
    amplitude
        Half the peak-to-peak height, in the signal's unit.
    frequency
        Frequency, Hz: positive.
    duty
        Fraction of each period that is high, in (0, 1].
    phase
        Phase at t = 0, rad (2π is one period).
    bias
        Constant offset (the mean for duty 0.5).
    width
        Port width; every component carries the same wave.

    Example: ``Square(amplitude=1.0, frequency=2.0)`` is +1 on [0, 0.25), −1 on
    [0.25, 0.5), ...
    """

    def __init__(
        self,
        amplitude: float = 1.0,
        frequency: float = 1.0,
        duty: float = 0.5,
        phase: float = 0.0,
        bias: float = 0.0,
        width: int = 1,
    ) -> None:
        name = "square"
        self.amplitude = finite_number(name, "amplitude", amplitude)
        self.frequency = finite_number(name, "frequency", frequency)
        if self.frequency <= 0.0:
            raise ParameterError(f"{name}: frequency must be positive, got {frequency!r}")
        self.duty = _duty(name, duty)
        self.phase = finite_number(name, "phase", phase)
        self.bias = finite_number(name, "bias", bias)
        self.width = check_width(name, width)
        super().__init__(outputs={"y": width}, feedthrough=False)

    def output(self, t, state, inputs):
        cycles = self.frequency * t + self.phase / (2.0 * math.pi)
        value = ops.where(
            _high(cycles, self.duty), self.bias + self.amplitude, self.bias - self.amplitude
        )
        return ((value,) * self.width,)

    @property
    def has_time_events(self) -> bool:
        return True

    def next_time_event(self, t: float) -> float:
        """The next edge after ``t`` (s): where the wave turns high or low."""
        start = -self.phase / (2.0 * math.pi) / self.frequency
        return next_edge(t, start, 1.0 / self.frequency, self.duty, -math.inf)
