"""Integrator: y = K ∫u dt, continuous (integrated by the run's solver) or discrete.

The discrete methods are forward Euler, backward Euler and the trapezoidal rule at a
sample period; ``method: continuous`` makes the state a continuous state of the run.
"""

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
#: The integrator's method that is no sampling rule: the solver integrates ẋ = K u.
CONTINUOUS = "continuous"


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
    """An integrator, y = K ∫u dt, limited to [lower, upper], with optional reset.

    With ``method: continuous`` it is a continuous block (``dt`` is not used): y = x,
    ẋ = K u, integrated by the run's solver between ticks, per component. At a limit the
    state stays there while K u pushes outward (ẋ = 0 then) and leaves it as soon as K u
    turns. Both instants are events that the solver locates in time (not at ticks): the
    surfaces x − upper and x − lower (one per finite limit) tell when a limit is reached,
    and the state is put exactly onto it; a surface ±K u tells when the held integrator
    is let go. Which of free, held at upper, held at lower is a discrete mode of the
    state (after the n integrals), so the right-hand side is smooth within every solver
    step and the events are located to the solver's 1e-12 s (a limit tested on x inside
    the right-hand side would make the step across it inexact). At a tick the mode also
    follows the input there (a held integrator whose K u has turned is let go, a free
    one at a limit pushed outward is held), which covers inputs that jump at ticks. y
    depends on the state alone (no direct feedthrough). A reset (below) takes effect at
    the tick where reset > 0.5: the integration from that tick on starts from
    ``initial``, while the output at the tick itself is still the integral up to it.

    The discrete methods sample the integral every ``dt``. With h = K·dt and x the
    state (x[0] = ``initial``), per component:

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
        Sample period of the discrete methods, s (not used by ``continuous``).
    method
        ``forward_euler`` (default), ``backward_euler``, ``trapezoidal``, or
        ``continuous`` (ẋ = K u integrated by the run's solver).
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
    ``DiscreteIntegrator(K=2.0, method="continuous", upper=0.5)`` fed u = 1 outputs 2t,
    and 0.5 from t = 0.25 s on (an event of the solver at 0.25 s).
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
        #: Whether the solver integrates the state (method continuous).
        self.is_continuous_method = method == CONTINUOUS
        if self.is_continuous_method:
            period, self._c = 1.0, 0.0  # h = K: the rate of the state, ẋ = K u
        else:
            if not isinstance(method, str) or method not in METHODS:
                raise ParameterError(
                    f"{name}: method must be one of {', '.join([*METHODS, CONTINUOUS])}, "
                    f"got {method!r}"
                )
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
        if self.is_continuous_method:
            self._surfaces = _limit_surfaces(self._lo, self._hi)
            #: The components with a finite limit (in some member): each has a mode.
            self._limited = tuple(i for i in range(n) if any(sf[0] == i for sf in self._surfaces))
            self._mode_of = {i: n + j for j, i in enumerate(self._limited)}
            super().__init__(
                inputs=inputs,
                outputs={"y": n},
                feedthrough=False,
                continuous_states=n,
                zero_crossings=len(self._surfaces) + len(self._limited),
            )
        else:
            super().__init__(
                inputs=inputs, outputs={"y": n}, feedthrough=feedthrough, sample_time=dt
            )
        # The increment of the current input in the output: h·u (backward Euler), h/2·u
        # (trapezoidal); the trapezoidal state adds the same h/2·u once more.
        self._part = tuple(self._c * h for h in self._h)

    @property
    def members(self) -> int | None:
        return count_members(self.K, self.initial, self.lower, self.upper)

    def initial_state(self) -> tuple:
        if self.is_continuous_method:  # the integrals, then one mode per limited component
            return (*self._x0, *(0.0 for _ in self._limited))
        return self._x0

    def output(self, t, state, inputs):
        if self.is_continuous_method:  # the integrals alone
            return (tuple(state[: self.width]),)
        if self._c == 0.0:  # forward Euler: the state alone (u may not be computed yet)
            return (tuple(state),)
        parts = zip(state, self._part, inputs[0], self._lo, self._hi, strict=True)
        return (tuple(ops.clip(x + p * u, lo, hi) for x, p, u, lo, hi in parts),)

    def update(self, t, state, inputs):
        u = inputs[0]
        if self.is_continuous_method:  # the solver integrates; a tick resets, sets modes
            return self._tick(state, inputs)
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

    # -- method continuous --------------------------------------------------------------------
    #
    # The state is (x_1, ..., x_n, m_1, ...): the integrals, then a mode per limited
    # component, m = 0 free, +1 held at upper, −1 held at lower. The surfaces are those
    # of _limit_surfaces (a limit reached), then one per mode: where(m = 0, 1, m K u),
    # which falls through 0 when the held integrator's rate turns inward.

    def derivatives(self, t, state, inputs):
        """ẋ = K u (units of y per s) where free, 0 where held at a limit (by the mode)."""
        rates = [k * u for k, u in zip(self._h, inputs[0], strict=True)]
        for i, j in self._mode_of.items():
            rates[i] = ops.where(state[j] == 0.0, rates[i], 0.0)
        return tuple(rates)

    def zero_crossings(self, t, state, inputs):
        """x − limit for each finite limit (reached), then where(m = 0, 1, m K u) (let go)."""
        reach = [
            state[i] - limit if s is None else s * (state[i] - limit) + c
            for i, limit, s, c, _ in self._surfaces
        ]
        let_go = [
            ops.where(state[j] == 0.0, 1.0, state[j] * (self._h[i] * inputs[0][i]))
            for i, j in self._mode_of.items()
        ]
        return (*reach, *let_go)

    def on_crossing(self, t, state, inputs, crossed):
        """A limit reached: the state onto it, held; the rate turned: let go."""
        new = list(state)
        reach = len(self._surfaces)
        for (_i, j), flag in zip(self._mode_of.items(), crossed[reach:], strict=True):
            new[j] = ops.where(flag < 0.0, 0.0, new[j])
        for (i, limit, _s, _c, upward), flag in zip(self._surfaces, crossed[:reach], strict=True):
            reached = flag > 0.0 if upward else flag < 0.0
            new[i] = ops.where(reached, limit, new[i])
            j = self._mode_of[i]
            new[j] = ops.where(reached, 1.0 if upward else -1.0, new[j])
        for i in self._limited:
            new[i] = ops.clip(new[i], self._lo[i], self._hi[i])
        return tuple(new)

    def _tick(self, state, inputs):
        """The state after a tick: the reset, then each mode set by the input at the tick."""
        new = list(state)
        if self.reset:
            restart = inputs[1][0] > 0.5
            for i, x0 in enumerate(self._x0):
                new[i] = ops.where(restart, x0, new[i])
            for j in self._mode_of.values():
                new[j] = ops.where(restart, 0.0, new[j])
        for i, j in self._mode_of.items():
            x, m, rate = new[i], new[j], self._h[i] * inputs[0][i]
            lo, hi = self._lo[i], self._hi[i]
            m = ops.where(((m > 0.0) & (rate < 0.0)) | ((m < 0.0) & (rate > 0.0)), 0.0, m)
            m = ops.where((x >= hi) & (rate > 0.0), 1.0, m)
            new[j] = ops.where((x <= lo) & (rate < 0.0), -1.0, m)
            new[i] = ops.clip(x, lo, hi)
        return tuple(new)


def _limit_surfaces(lower: tuple, upper: tuple) -> tuple[tuple[int, Any, Any, Any, bool], ...]:
    """The zero-crossing surfaces of the continuous integrator's finite limits.

    Each is (component i, the limit, s, c, upward): the surface is x_i − limit where the
    limit is finite in every member (s, c None); where it is finite in some members only,
    s·(x_i − limit) + c, with s = 1, c = 0 in those and s = 0, c = ∓1 (a constant sign,
    never a crossing) in the others. A limit infinite in every member has no surface.
    ``upward`` tells an upper limit (reached rising) from a lower one.
    """
    surfaces = []
    for bound, upward in ((upper, True), (lower, False)):
        for i, limit in enumerate(bound):
            finite = np.isfinite(limit)
            if not np.any(finite):
                continue
            if np.all(finite):
                surfaces.append((i, limit, None, None, upward))
                continue
            s = finite.astype(float)  # members: some finite, some not
            c = np.where(finite, 0.0, -1.0 if upward else 1.0)
            surfaces.append((i, np.where(finite, limit, 0.0), s, c, upward))
    return tuple(surfaces)
