"""Sine source: y = amplitude sin(2π f t + phase) + bias."""

from __future__ import annotations

import math

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.library.registry import register


@register("sine")
class Sine(Block):
    """A sine wave, y = amplitude · sin(2π · frequency · t + phase) + bias, in every component.

    Parameters
    ----------
    amplitude
        Peak value, in the signal's unit.
    frequency
        Frequency in Hz (cycles per second, not rad/s).
    phase
        Phase at t = 0, rad.
    bias
        Constant offset added to the wave.
    width
        Port width; every component carries the same wave.
    """

    def __init__(
        self,
        amplitude: float = 1.0,
        frequency: float = 1.0,
        phase: float = 0.0,
        bias: float = 0.0,
        width: int = 1,
    ) -> None:
        self.amplitude = amplitude
        self.frequency = frequency
        self.phase = phase
        self.bias = bias
        self.width = width
        super().__init__(outputs={"y": width}, feedthrough=False)

    def output(self, t, state, inputs):
        value = self.amplitude * ops.sin(2 * math.pi * self.frequency * t + self.phase) + self.bias
        return ((value,) * self.width,)
