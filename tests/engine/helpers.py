"""Small blocks for engine tests: each one's behaviour is obvious by reading it."""

from __future__ import annotations

from blocks import Block, Diagram
from blocks.library import Constant, Gain, Sum, UnitDelay


class Counter(Block):
    """Counts its own hits: state n, output n (no feedthrough)."""

    def __init__(self, dt: float | None = None, offset: float = 0.0) -> None:
        from blocks import SampleTime

        self.dt = dt
        self.offset = offset
        super().__init__(
            outputs={"n": 1},
            feedthrough=False,
            sample_time=None if dt is None else SampleTime(dt, offset),
        )

    def initial_state(self) -> tuple:
        return (0.0,)

    def output(self, t, state, inputs):
        return (state,)

    def update(self, t, state, inputs):
        return (state[0] + 1.0,)


class Clock(Block):
    """y = t, the time the block sees at its hit."""

    def __init__(self, dt: float | None = None, offset: float = 0.0) -> None:
        from blocks import SampleTime

        self.dt = dt
        self.offset = offset
        super().__init__(
            outputs={"t": 1},
            feedthrough=False,
            sample_time=None if dt is None else SampleTime(dt, offset),
        )

    def output(self, t, state, inputs):
        return ((t,),)


class Probe(Block):
    """Passes u through to y and logs the order in which probes compute outputs."""

    log: list[str] = []

    def __init__(self, tag: str, feedthrough: bool = True, width: int = 1) -> None:
        self.tag = tag
        self.feedthrough = feedthrough
        self.width = width
        super().__init__(inputs={"u": width}, outputs={"y": width}, feedthrough=feedthrough)

    def initial_state(self) -> tuple:
        return () if self.feedthrough else (0.0,) * self.width

    def output(self, t, state, inputs):
        Probe.log.append(self.tag)
        return (tuple(inputs[0]),) if self.feedthrough else (state,)

    def update(self, t, state, inputs):
        return tuple(inputs[0])


def growing(gain: float = 10.0) -> Diagram:
    """z[k+1] = gain * z[k] + 1: overflows to inf after a few hundred ticks."""
    d = Diagram()
    d.add("one", Constant(1.0))
    d.add("z", UnitDelay())
    d.add("g", Gain(gain))
    d.add("s", Sum("++"))
    d.connect("z.y", "g.u")
    d.connect("g.y", "s.u1")
    d.connect("one.y", "s.u2")
    d.connect("s.y", "z.u")
    d.record("z.y", "g.y")
    return d
