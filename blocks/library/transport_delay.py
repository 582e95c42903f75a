"""Transport delay in whole samples: y[k] = u[k − n]."""

from __future__ import annotations

from typing import Any

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.library.checks import check_count, finite_vector, optional_period
from blocks.library.integrator import check_width
from blocks.library.registry import register

#: The most state components (ticks × width) a transport delay keeps: 8 bytes each, a few
#: copies of them in a compiled run (80 MB for the state alone at this limit).
MAX_COMPONENTS = 10_000_000


@register("transport_delay")
class TransportDelay(Block):
    """Delays u by a whole number n of samples: y[k] = u[k − n], and ``initial`` for k < n.

    The delay is n·dt seconds (n base steps when dt is None). The state holds the last n
    inputs, newest first, (u[k−1], ..., u[k−n]); each hit shifts it by one (``ops.shift``).
    The state is one array of the compiled program (``array_state``), so a delay of
    100,000 samples (100 s at 1 kHz) compiles as fast as one of 3; a hit copies the
    n·width components once (about 35 µs a hit for 100,000 compiled, 55–80 µs as
    generated Python, on the 2-core development machine). y depends on the state alone
    (no direct feedthrough), so the block breaks algebraic loops; n = 1 is a ``unit_delay``.

    Parameters
    ----------
    ticks
        The delay n, in samples: a whole number ≥ 1, ticks × width at most 10,000,000.
    initial
        Output for the first n hits (units of u): scalar or one per component (may be
        ``Members``).
    dt
        Sample period, s; None delays by base steps.
    width
        Width of u and y.

    Example: ``TransportDelay(ticks=3, dt=0.01)`` delays by 30 ms: fed 1, 2, 3, 4, 5 it
    outputs 0, 0, 0, 1, 2.
    """

    array_state = True  # the state is one array of the compiled program

    def __init__(
        self, ticks: int = 1, initial: Any = 0.0, dt: float | None = None, width: int = 1
    ) -> None:
        self.ticks = ticks
        self.initial = initial
        self.dt = dt
        self.width = width
        name = "transport_delay"
        n = check_width(name, width)
        check_count(name, "ticks", ticks, 1, MAX_COMPONENTS // n)
        self._x0 = finite_vector(name, "initial", initial, n) * ticks
        super().__init__(
            inputs={"u": n},
            outputs={"y": n},
            feedthrough=False,
            sample_time=optional_period(name, dt),
        )

    @property
    def members(self) -> int | None:
        return count_members(self.initial)

    def initial_state(self) -> tuple:
        return self._x0

    def output(self, t, state, inputs):
        return (tuple(state[-self.width :]),)  # u[k − n]

    def update(self, t, state, inputs):
        if self.ticks == 1:
            return tuple(inputs[0])
        return ops.shift(state, inputs[0])  # u[k], u[k−1], ..., u[k−n+1]
