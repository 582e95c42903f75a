"""Relay: on/off output with hysteresis between an on and an off threshold."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.errors import ParameterError
from blocks.library.checks import finite_vector, optional_period
from blocks.library.integrator import check_width
from blocks.library.registry import register


@register("relay")
class Relay(Block):
    """A relay with hysteresis (Simulink's Relay): on at u ≥ on_threshold, off at u ≤ off_threshold.

    Per component, with a mode m (1 on, 0 off):

    * m[k] = 1 if u[k] ≥ on_threshold,
    * m[k] = 0 if u[k] ≤ off_threshold (and u[k] < on_threshold),
    * m[k] = m[k−1] in between (the hysteresis band),

    y[k] = on_value where m[k] = 1, else off_value; m[−1] = 1 if ``initially_on`` else 0.
    The mode is the block's state; y depends on u directly. A NaN input keeps the mode.

    Parameters
    ----------
    on_threshold
        Input at or above which the relay switches on, in the units of u: scalar or one per
        component (may be ``Members``).
    off_threshold
        Input at or below which it switches off, not above ``on_threshold`` (may be
        ``Members``).
    on_value
        Output while on, in the units of y (may be ``Members``).
    off_value
        Output while off (may be ``Members``).
    initially_on
        Whether the relay is on before the first hit.
    dt
        Sample period, s; None runs at every base step.
    width
        Width of u and y.

    Example: ``Relay(0.5, -0.5)`` fed 0, 0.6, 0.2, −0.4, −0.6, 0.3 outputs 0, 1, 1, 1, 0, 0.
    """

    tunable_parameters = frozenset({"on_threshold", "off_threshold", "on_value", "off_value"})

    def __init__(
        self,
        on_threshold: Any = 0.5,
        off_threshold: Any = -0.5,
        on_value: Any = 1.0,
        off_value: Any = 0.0,
        initially_on: bool = False,
        dt: float | None = None,
        width: int = 1,
    ) -> None:
        self.on_threshold = on_threshold
        self.off_threshold = off_threshold
        self.on_value = on_value
        self.off_value = off_value
        self.initially_on = initially_on
        self.dt = dt
        self.width = width
        name = "relay"
        n = check_width(name, width)
        self._on = finite_vector(name, "on_threshold", on_threshold, n)
        self._off = finite_vector(name, "off_threshold", off_threshold, n)
        if any(np.any(off > on) for on, off in zip(self._on, self._off, strict=True)):
            raise ParameterError(
                f"{name}: off_threshold {off_threshold!r} exceeds on_threshold {on_threshold!r}"
            )
        self._y_on = finite_vector(name, "on_value", on_value, n)
        self._y_off = finite_vector(name, "off_value", off_value, n)
        if not isinstance(initially_on, bool):
            raise ParameterError(
                f"{name}: initially_on must be true or false, got {initially_on!r}"
            )
        super().__init__(inputs={"u": n}, outputs={"y": n}, sample_time=optional_period(name, dt))

    @property
    def members(self) -> int | None:
        return count_members(self.on_threshold, self.off_threshold, self.on_value, self.off_value)

    def initial_state(self) -> tuple:
        return (1.0 if self.initially_on else 0.0,) * self.width

    def _modes(self, state, inputs):
        parts = zip(inputs[0], state, self._on, self._off, strict=True)
        return tuple(
            ops.where(u >= on, 1.0, ops.where(u <= off, 0.0, m)) for u, m, on, off in parts
        )

    def output(self, t, state, inputs):
        parts = zip(self._modes(state, inputs), self._y_on, self._y_off, strict=True)
        return (tuple(ops.where(m == 1.0, a, b) for m, a, b in parts),)

    def update(self, t, state, inputs):
        return self._modes(state, inputs)
