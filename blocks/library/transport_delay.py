"""Transport delay in whole samples: y[k] = u[k − n]."""

from __future__ import annotations

from typing import Any

from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.library.checks import check_count, finite_vector, optional_period
from blocks.library.integrator import check_width
from blocks.library.registry import register

#: The most state components (ticks × width) a transport delay keeps: each is a copy per
#: hit in the generated tick program, and numba's compile time grows faster than their
#: number (on the 2-core development machine about 8 s for 50, 20 s for 200, 230 s for 500,
#: over 280 s for 1000).
MAX_COMPONENTS = 256


@register("transport_delay")
class TransportDelay(Block):
    """Delays u by a whole number n of samples: y[k] = u[k − n], and ``initial`` for k < n.

    The delay is n·dt seconds (n base steps when dt is None). The state holds the last n
    inputs, newest first, (u[k−1], ..., u[k−n]); each hit shifts it by one (a shift
    register: every component is copied, so a long delay of a wide signal costs n·width
    copies per hit, at most 256 components). y depends on the state alone (no direct
    feedthrough), so the block breaks algebraic loops; n = 1 is a ``unit_delay``.

    Parameters
    ----------
    ticks
        The delay n, in samples: a whole number ≥ 1, ticks × width at most 256 (a longer delay:
        a slower ``dt``, or several blocks in a row).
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
        return (*inputs[0], *state[: -self.width])  # u[k], u[k−1], ..., u[k−n+1]
