"""Chirp source: a sine whose frequency sweeps linearly from f0 to f1 over T seconds."""

from __future__ import annotations

import math

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.errors import ParameterError
from blocks.library.checks import finite_number
from blocks.library.integrator import check_width
from blocks.library.registry import register


@register("chirp")
class Chirp(Block):
    """A linear sweep, y = amplitude · sin(2π (f0 t + (f1 − f0) t²/(2T)) + phase) + bias.

    The instantaneous frequency f0 + (f1 − f0) t/T (Hz) goes from f0 at t = 0 to f1 at
    t = T and keeps rising (or falling) at the same rate after T, as Simulink's Chirp
    Signal and ``scipy.signal.chirp(t, f0, T, f1, method="linear", phi=degrees(phase) − 90)``.

    Parameters
    ----------
    amplitude
        Peak value, in the signal's unit.
    f0
        Frequency at t = 0, Hz.
    f1
        Frequency at t = T, Hz.
    T
        Time the sweep reaches f1, s: positive.
    phase
        Phase at t = 0, rad.
    bias
        Constant offset added to the wave.
    width
        Port width; every component carries the same wave.

    Example: ``Chirp(f0=0.1, f1=10.0, T=20.0)`` sweeps 0.1 Hz to 10 Hz in 20 s, for a
    frequency response from one run.
    """

    def __init__(
        self,
        amplitude: float = 1.0,
        f0: float = 1.0,
        f1: float = 10.0,
        T: float = 10.0,
        phase: float = 0.0,
        bias: float = 0.0,
        width: int = 1,
    ) -> None:
        name = "chirp"
        self.amplitude = finite_number(name, "amplitude", amplitude)
        self.f0 = finite_number(name, "f0", f0)
        self.f1 = finite_number(name, "f1", f1)
        self.T = finite_number(name, "T", T)
        if self.T <= 0.0:
            raise ParameterError(f"{name}: T must be positive, got {T!r}")
        self.phase = finite_number(name, "phase", phase)
        self.bias = finite_number(name, "bias", bias)
        self.width = check_width(name, width)
        super().__init__(outputs={"y": width}, feedthrough=False)

    def output(self, t, state, inputs):
        rate = (self.f1 - self.f0) / (2.0 * self.T)  # half the sweep rate, Hz/s
        angle = 2.0 * math.pi * (self.f0 * t + rate * (t * t)) + self.phase
        value = self.amplitude * ops.sin(angle) + self.bias
        return ((value,) * self.width,)
