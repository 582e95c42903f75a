"""Small continuous blocks for engine tests, each written from its equation.

They are the engine's test fixtures, not the library's blocks: the library's
integrator and lti are tested against python-control in tests/library.
"""

from __future__ import annotations

from blocks import Block
from blocks.engine import ops


class Decay(Block):
    """ẋ = −a x + u, y = x: a first-order lag with a continuous state."""

    def __init__(self, a: float = 1.0, x0: float = 1.0, with_input: bool = False) -> None:
        self.a, self.x0, self.with_input = a, x0, with_input
        super().__init__(
            inputs={"u": 1} if with_input else {},
            outputs={"y": 1},
            feedthrough=False,
            continuous_states=1,
        )

    def initial_state(self) -> tuple:
        return (self.x0,)

    def output(self, t, state, inputs):
        return ((state[0],),)

    def derivatives(self, t, state, inputs):
        u = inputs[0][0] if self.with_input else 0.0
        return (-self.a * state[0] + u,)


class StateSpace2(Block):
    """A second-order plant ẍ = −w² x − 2 z w ẋ + u, outputs y = x (no feedthrough)."""

    def __init__(self, w: float = 2.0, z: float = 0.3) -> None:
        self.w, self.z = w, z
        super().__init__(inputs={"u": 1}, outputs={"y": 1}, feedthrough=False, continuous_states=2)

    def initial_state(self) -> tuple:
        return (0.0, 0.0)

    def output(self, t, state, inputs):
        return ((state[0],),)

    def derivatives(self, t, state, inputs):
        x, v = state
        w, z = self.w, self.z
        return (v, -w * w * x - 2.0 * z * w * v + inputs[0][0])


class Integrate(Block):
    """ẋ = u, y = x."""

    def __init__(self) -> None:
        super().__init__(inputs={"u": 1}, outputs={"y": 1}, feedthrough=False, continuous_states=1)

    def initial_state(self) -> tuple:
        return (0.0,)

    def output(self, t, state, inputs):
        return ((state[0],),)

    def derivatives(self, t, state, inputs):
        return (inputs[0][0],)


class BouncingBall(Block):
    """A ball dropped from h0: ḣ = v, v̇ = −g; at h = 0 falling, v → −e v. Outputs h, v.

    With ``test_direction=False`` the event does not ask which way h crossed zero:
    v → −e v at every crossing (so a crossing seen again on the way up would send
    the ball through the floor).
    """

    def __init__(
        self, h0: float = 1.0, e: float = 0.8, g: float = 9.81, test_direction: bool = True
    ) -> None:
        self.h0, self.e, self.g, self.test_direction = h0, e, g, test_direction
        super().__init__(
            outputs={"h": 1, "v": 1}, feedthrough=False, continuous_states=2, zero_crossings=1
        )

    def initial_state(self) -> tuple:
        return (self.h0, 0.0)

    def output(self, t, state, inputs):
        return ((state[0],), (state[1],))

    def derivatives(self, t, state, inputs):
        return (state[1], -self.g)

    def zero_crossings(self, t, state, inputs):
        return (state[0],)

    def on_crossing(self, t, state, inputs, crossed):
        h, v = state
        if not self.test_direction:
            return (h, -self.e * v)
        falling = crossed[0] < 0.0
        return (h, ops.where(falling, -self.e * v, v))


class Thermostat(Block):
    """A heater with hysteresis: Ṫ = −(T − Ta)/τ + P·on; on switches off at T = hi, on at lo.

    State (T, on): one continuous component and a discrete mode, changed only at events.
    """

    def __init__(self, lo: float = 19.0, hi: float = 21.0, tau: float = 10.0) -> None:
        self.lo, self.hi, self.tau = lo, hi, tau
        super().__init__(
            outputs={"T": 1, "on": 1}, feedthrough=False, continuous_states=1, zero_crossings=2
        )

    def initial_state(self) -> tuple:
        return (20.0, 1.0)

    def output(self, t, state, inputs):
        return ((state[0],), (state[1],))

    def derivatives(self, t, state, inputs):
        T, on = state
        return (-(T - 15.0) / self.tau + 1.5 * on,)

    def zero_crossings(self, t, state, inputs):
        T, _on = state
        return (T - self.hi, T - self.lo)

    def on_crossing(self, t, state, inputs, crossed):
        T, on = state
        on = ops.where(crossed[0] > 0.0, 0.0, on)
        on = ops.where(crossed[1] < 0.0, 1.0, on)
        return (T, on)


class NaNAfter(Block):
    """ẋ = x² + 1/t1²: x = tan(t/t1)/t1 runs away at t = π t1 / 2 (no finite value past it)."""

    def __init__(self, t1: float = 0.5) -> None:
        self.t1 = t1
        super().__init__(outputs={"y": 1}, feedthrough=False, continuous_states=1)

    def initial_state(self) -> tuple:
        return (0.0,)

    def output(self, t, state, inputs):
        return ((state[0],),)

    def derivatives(self, t, state, inputs):
        return (state[0] * state[0] + 1.0 / (self.t1 * self.t1),)


class Stiff(Block):
    """Van der Pol with μ = 1000: the classic stiff oscillator (x, ẋ)."""

    def __init__(self, mu: float = 1000.0) -> None:
        self.mu = mu
        super().__init__(outputs={"y": 1}, feedthrough=False, continuous_states=2)

    def initial_state(self) -> tuple:
        return (2.0, 0.0)

    def output(self, t, state, inputs):
        return ((state[0],),)

    def derivatives(self, t, state, inputs):
        x, v = state
        return (v, self.mu * (1.0 - x * x) * v - x)
