"""Discrete integrator: y = K ∫u dt by forward Euler, backward Euler or the trapezoidal rule."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import Members, components, count_members
from blocks.errors import ParameterError
from blocks.library.registry import register

#: Integration methods and the share c of the current input's increment in the output:
#: y[k] = x[k] + c·h·u[k] (c = 0: no direct feedthrough).
METHODS = {"forward_euler": 0.0, "backward_euler": 1.0, "trapezoidal": 0.5}


def check_method(block: str, method: Any) -> float:
    """The c of ``method`` (see :data:`METHODS`); ParameterError naming ``block`` otherwise."""
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(f"{block}: method must be one of {', '.join(METHODS)}, got {method!r}")
    return METHODS[method]


def check_period(block: str, dt: Any) -> float:
    """``dt`` as a positive finite float; ParameterError naming ``block`` otherwise."""
    if isinstance(dt, Members):
        raise ParameterError(f"{block}: dt is a sample period and cannot be Members")
    try:
        value = float(dt)
    except (TypeError, ValueError):
        raise ParameterError(f"{block}: dt must be a sample period in s, got {dt!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise ParameterError(f"{block}: dt must be a positive, finite period in s, got {dt!r}")
    return value


def check_width(block: str, width: Any) -> int:
    """``width`` as a positive int; ParameterError naming ``block`` otherwise."""
    if not isinstance(width, int) or isinstance(width, bool) or width < 1:
        raise ParameterError(f"{block}: width must be a positive integer, got {width!r}")
    return width


def vector(block: str, name: str, value: Any, width: int) -> tuple[Any, ...]:
    """A parameter of ``width`` components (``components``), errors naming block and parameter."""
    try:
        result = components(value, width)
    except (ParameterError, TypeError, ValueError) as exc:
        message = getattr(exc, "message", str(exc))
        raise ParameterError(f"{block}: {name}: {message}") from None
    if any(np.any(np.isnan(c)) for c in result):
        raise ParameterError(f"{block}: {name} must be a number, got {value!r}")
    return result


@register("integrator")
class DiscreteIntegrator(Block):
    """A discrete-time integrator, y ≈ K ∫u dt, limited to [lower, upper], with optional reset.

    With h = K·dt and x the state (x[0] = ``initial``), per component:

    * ``forward_euler``:  y[k] = x[k];                 x[k+1] = clip(x[k] + h·u[k])
    * ``backward_euler``: y[k] = clip(x[k] + h·u[k]);   x[k+1] = y[k]
    * ``trapezoidal``:    y[k] = clip(x[k] + h/2·u[k]); x[k+1] = y[k] + h/2·u[k]

    so y[k] = y[k−1] + h·u[k−1], h·u[k] or h·(u[k] + u[k−1])/2 while no limit is reached
    (with y[−1] = ``initial`` and u[−1] = 0: the first hit of the last two methods already
    adds its increment, y[0] = initial + h·u[0] or initial + h/2·u[0]),
    and clip(·) = min(max(·, lower), upper) keeps the output within the limits: a limited
    integrator does not wind up, it leaves a limit as soon as its increment turns. Forward
    Euler has no direct feedthrough (it breaks algebraic loops); the other two methods
    feed u through to y.

    With ``reset=True`` the block has a second input ``reset`` (width 1, for every
    component): where reset[k] > 0.5 the state at the next hit is ``initial`` again, so the
    integration restarts as at t = 0 (the output at tick k itself is not changed, so a reset
    computed from y makes no algebraic loop).

    Parameters
    ----------
    K
        Gain, (units of y)/(units of u)/s: scalar or one per component (may be ``Members``).
    dt
        Sample period, s.
    method
        ``forward_euler`` (default), ``backward_euler`` or ``trapezoidal``.
    initial
        Initial state x[0], and the state a reset returns to (units of y): scalar or one per
        component, within [lower, upper] (may be ``Members``).
    lower
        Lower limit of the output (and of the state, which the trapezoidal rule keeps half
        an increment beyond y): scalar or one per component (may be ``Members``).
    upper
        Upper limit, not below ``lower`` (may be ``Members``).
    reset
        Whether the block has the ``reset`` input port.
    width
        Width of u and y.

    Example: ``DiscreteIntegrator(K=2.0, dt=0.1)`` fed u = 1 outputs 0, 0.2, 0.4, ... (a ramp
    of slope 2 per s); with ``upper=0.5`` it stays at 0.5 from the fourth hit on.
    """

    def __init__(
        self,
        K: Any = 1.0,
        dt: float = 0.01,
        method: str = "forward_euler",
        initial: Any = 0.0,
        lower: Any = -math.inf,
        upper: Any = math.inf,
        reset: bool = False,
        width: int = 1,
    ) -> None:
        self.K = K
        self.dt = dt
        self.method = method
        self.initial = initial
        self.lower = lower
        self.upper = upper
        self.reset = reset
        self.width = width
        name = "integrator"
        n = check_width(name, width)
        period = check_period(name, dt)
        self._c = check_method(name, method)
        if not isinstance(reset, bool):
            raise ParameterError(f"{name}: reset must be true or false, got {reset!r}")
        gains = vector(name, "K", K, n)
        if not all(np.all(np.isfinite(k)) for k in gains):
            raise ParameterError(f"{name}: K must be finite, got {K!r}")
        self._h = tuple(period * k for k in gains)
        self._lo = vector(name, "lower", lower, n)
        self._hi = vector(name, "upper", upper, n)
        self._x0 = vector(name, "initial", initial, n)
        if any(np.any(lo > hi) for lo, hi in zip(self._lo, self._hi, strict=True)):
            raise ParameterError(f"{name}: lower {lower!r} exceeds upper {upper!r}")
        for x0, lo, hi in zip(self._x0, self._lo, self._hi, strict=True):
            if np.any(x0 < lo) or np.any(x0 > hi) or not np.all(np.isfinite(x0)):
                raise ParameterError(
                    f"{name}: initial {initial!r} must be finite and within [lower, upper]"
                )
        inputs = {"u": n, "reset": 1} if reset else {"u": n}
        feedthrough: Any = False if self._c == 0.0 else {"y": ["u"]}
        super().__init__(inputs=inputs, outputs={"y": n}, feedthrough=feedthrough, sample_time=dt)
        # The increment of the current input in the output: h·u (backward Euler), h/2·u
        # (trapezoidal); the trapezoidal state adds the same h/2·u once more.
        self._part = tuple(self._c * h for h in self._h)

    @property
    def members(self) -> int | None:
        return count_members(self.K, self.initial, self.lower, self.upper)

    def initial_state(self) -> tuple:
        return self._x0

    def output(self, t, state, inputs):
        if self._c == 0.0:  # forward Euler: the state alone (u may not be computed yet)
            return (tuple(state),)
        parts = zip(state, self._part, inputs[0], self._lo, self._hi, strict=True)
        return (tuple(ops.clip(x + p * u, lo, hi) for x, p, u, lo, hi in parts),)

    def update(self, t, state, inputs):
        u = inputs[0]
        if self._c == 0.0:  # x[k+1] = clip(x[k] + h·u[k])
            parts = zip(state, self._h, u, self._lo, self._hi, strict=True)
            new = tuple(ops.clip(x + h * ui, lo, hi) for x, h, ui, lo, hi in parts)
        elif self._c == 1.0:  # x[k+1] = y[k]
            (new,) = self.output(t, state, inputs)
        else:  # x[k+1] = y[k] + h/2·u[k]
            (y,) = self.output(t, state, inputs)
            new = tuple(yi + p * ui for yi, p, ui in zip(y, self._part, u, strict=True))
        if not self.reset:
            return new
        restart = inputs[1][0] > 0.5
        return tuple(ops.where(restart, x0, x) for x0, x in zip(self._x0, new, strict=True))
