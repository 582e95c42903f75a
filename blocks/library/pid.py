"""Discrete PID controller with a filtered derivative and anti-windup at its own limits."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.errors import ParameterError
from blocks.library.integrator import check_method, check_period, check_width, vector
from blocks.library.registry import register

#: How the integral is kept from winding up while u is at a limit (Simulink's names).
ANTI_WINDUPS = ("clamping", "back_calculation", "none")


@register("pid")
class PID(Block):
    """A discrete PID controller, u = clip(Kp e + Ki ∫e dt + Kd ė_f, lower, upper).

    The input is the error ``e`` (form e = r − y upstream, with a ``sum`` of signs
    ``"+-"``); the output ``u`` depends on e directly (there is always a proportional
    path). Per component, with T = dt and c = 0, 1 or 1/2 for ``forward_euler``,
    ``backward_euler`` or ``trapezoidal`` (the same rule integrates the integral and
    the derivative filter's state):

    * integral:   I[k] = xi[k] + c·Ki·T·e[k]
    * derivative: D[k] = (Kd·e[k] − xd[k]) / (Tf + c·T);   xd[k+1] = xd[k] + T·D[k]
    * output:     v[k] = Kp·e[k] + I[k] + D[k];   u[k] = clip(v[k], lower, upper)
    * the integral's state with ``anti_windup: clamping`` (the default; conditional
      integration): xi[k+1] = xi[k] if v[k] > upper and Ki·e[k] > 0, or v[k] < lower and
      Ki·e[k] < 0; else xi[k+1] = xi[k] + Ki·T·e[k]
    * with ``back_calculation``: xi[k+1] = xi[k] + T·(Ki·e[k] + Kb·(u[k] − v[k])): while u
      is limited the integral is pulled back towards the limit at the rate Kb; under a held
      error it settles where v = upper + Ki·e/Kb (nearer the limit for a larger Kb)
    * with ``none``: xi[k+1] = xi[k] + Ki·T·e[k] always (the integral winds up)

    Windup is stopped at the block's **own** limits alone: a limit elsewhere in the diagram
    (a ``saturation`` downstream, an actuator's range inside the plant) is not seen, and
    the integral winds up against it. Give the PID the actuator's limits as ``lower`` and
    ``upper`` (a saturation downstream then changes nothing); the block has no tracking
    input for a limit it cannot know.

    D is the derivative through the first-order filter Kd·s/(Tf·s + 1) = Kd·N·s/(s + N),
    N = 1/Tf, discretized by the chosen rule; both states start at 0. It acts on the
    error, so a step of the reference kicks u (by Kd/(Tf + c·T) per unit step). The filter's
    discrete pole, 1 − T/(Tf + c·T), must lie inside the unit circle: forward Euler
    needs Tf > dt/2 and the trapezoidal rule Tf > 0; backward Euler also takes Tf = 0,
    which is then the exact unfiltered backward difference D[k] = Kd·(e[k] − e[k−1])/T
    (with e[−1] = 0). Where Kd = 0 there is no derivative path and Tf is not checked.

    Parameters
    ----------
    Kp
        Proportional gain, (units of u)/(units of e): scalar or one per component (the
        gains, Tf and the limits may be ``Members``).
    Ki
        Integral gain, (units of u)/(units of e)/s.
    Kd
        Derivative gain, (units of u)·s/(units of e).
    Tf
        Time constant of the derivative filter, s (N = 1/Tf): above dt/2 for
        ``forward_euler``, positive for ``trapezoidal``, non-negative for
        ``backward_euler`` (checked where Kd ≠ 0).
    dt
        Sample period, s.
    lower
        Lower limit of u (−inf for none): scalar or one per component.
    upper
        Upper limit of u, not below ``lower`` (inf for none).
    method
        How the integral and the derivative filter are discretized: ``forward_euler``
        (default), ``backward_euler`` or ``trapezoidal``.
    width
        Width of e and u (independent controllers with the same or per-component gains).

    anti_windup
        ``clamping`` (default: the integral holds while u is at a limit and e would push
        it further), ``back_calculation`` (the integral tracks the limit at rate ``Kb``)
        or ``none``; acts at ``lower`` and ``upper`` only.
    Kb
        Back-calculation gain, 1/s (used with ``back_calculation``): positive, with
        Kb·dt below 2 (the tracking is then stable); 1/Kb is the time the integral takes
        to follow the limit. Scalar or one per component (may be ``Members``).

    Example: ``PID(Kp=2.0, Ki=1.0, Kd=0.1, Tf=0.02, dt=0.01, lower=-5, upper=5)``; a unit
    error step gives u[0] = 2 + 0.1/0.02 = 7, clipped to 5, and the integral holds still
    while u is at the limit.
    """

    tunable_parameters = frozenset({"Kp", "Ki", "Kd"})

    def __init__(
        self,
        Kp: Any = 1.0,
        Ki: Any = 0.0,
        Kd: Any = 0.0,
        Tf: Any = 0.1,
        dt: float = 0.01,
        lower: Any = -math.inf,
        upper: Any = math.inf,
        method: str = "forward_euler",
        width: int = 1,
        anti_windup: str = "clamping",
        Kb: Any = 1.0,
    ) -> None:
        self.Kp = Kp
        self.Ki = Ki
        self.Kd = Kd
        self.Tf = Tf
        self.dt = dt
        self.lower = lower
        self.upper = upper
        self.method = method
        self.width = width
        self.anti_windup = anti_windup
        self.Kb = Kb
        name = "pid"
        n = check_width(name, width)
        T = check_period(name, dt)
        c = check_method(name, method)
        self._kp = vector(name, "Kp", Kp, n)
        self._ki = vector(name, "Ki", Ki, n)
        self._kd = vector(name, "Kd", Kd, n)
        tf = vector(name, "Tf", Tf, n)
        self._lo = vector(name, "lower", lower, n)
        self._hi = vector(name, "upper", upper, n)
        for label, raw, values in (
            ("Kp", Kp, self._kp),
            ("Ki", Ki, self._ki),
            ("Kd", Kd, self._kd),
        ):
            if not all(np.all(np.isfinite(v)) for v in values):
                raise ParameterError(f"{name}: {label} must be finite, got {raw!r}")
        if any(np.any(lo > hi) for lo, hi in zip(self._lo, self._hi, strict=True)):
            raise ParameterError(f"{name}: lower {lower!r} exceeds upper {upper!r}")
        if anti_windup not in ANTI_WINDUPS:
            raise ParameterError(
                f"{name}: anti_windup must be clamping, back_calculation or none, "
                f"got {anti_windup!r}",
                parameter="anti_windup",
            )
        #: T·Kb per component: the share of (u − v) that back-calculation feeds back a hit.
        self._tb = (
            tuple(T * k for k in _tracking_gains(name, Kb, n, T))
            if anti_windup == "back_calculation"
            else ()
        )
        least = {"forward_euler": T / 2, "trapezoidal": 0.0}.get(method)
        # A component with Kd = 0 (in every member) has no derivative path, and no filter to check.
        self._has_d = tuple(bool(np.any(k != 0.0)) for k in self._kd)
        for x, has_d in zip(tf, self._has_d, strict=True):
            if not np.all(np.isfinite(x)):
                raise ParameterError(f"{name}: Tf must be finite, got {Tf!r}")
            if not has_d:
                continue
            if least is None and np.any(x < 0.0):
                raise ParameterError(f"{name}: Tf must be at least 0 s, got {Tf!r}")
            if least is not None and np.any(x <= least):
                raise ParameterError(
                    f"{name}: Tf must exceed {least!r} s for method {method} (the derivative "
                    f"filter's pole 1 − dt/(Tf + c·dt) must lie inside the unit circle), "
                    f"got {Tf!r}"
                )
        self._gi = tuple(T * k for k in self._ki)  # Ki·T: the integral's increment per e
        self._ci = None if c == 0.0 else tuple(c * g for g in self._gi)  # c·Ki·T: e[k]'s share
        self._den = tuple(x + c * T for x in tf)  # Tf + c·T
        self._T = T
        super().__init__(inputs={"e": n}, outputs={"u": n}, sample_time=dt)

    @property
    def members(self) -> int | None:
        return count_members(self.Kp, self.Ki, self.Kd, self.Tf, self.lower, self.upper, self.Kb)

    def initial_state(self) -> tuple:
        return (0.0,) * (2 * self.width)

    def _terms(self, state, e):
        """Per component: the unlimited sum v and the derivative D (None without one)."""
        n = self.width
        xi, xd = state[:n], state[n:]
        for i in range(n):
            integral = xi[i] if self._ci is None else xi[i] + self._ci[i] * e[i]
            v = self._kp[i] * e[i] + integral
            if not self._has_d[i]:
                yield v, None
                continue
            d = (self._kd[i] * e[i] - xd[i]) / self._den[i]
            yield v + d, d

    def output(self, t, state, inputs):
        return (
            tuple(
                ops.clip(v, lo, hi)
                for (v, _), lo, hi in zip(
                    self._terms(state, inputs[0]), self._lo, self._hi, strict=True
                )
            ),
        )

    def update(self, t, state, inputs):
        (e,) = inputs
        n = self.width
        xi, xd = state[:n], state[n:]
        integrals, filters = [], []
        for i, (v, d) in enumerate(self._terms(state, e)):
            step = self._gi[i] * e[i]
            if self.anti_windup == "clamping":
                winding = ((v > self._hi[i]) & (step > 0.0)) | ((v < self._lo[i]) & (step < 0.0))
                integrals.append(ops.where(winding, xi[i], xi[i] + step))
            elif self.anti_windup == "back_calculation":
                u = ops.clip(v, self._lo[i], self._hi[i])
                integrals.append(xi[i] + (step + self._tb[i] * (u - v)))
            else:
                integrals.append(xi[i] + step)
            filters.append(xd[i] if d is None else xd[i] + self._T * d)
        return (*integrals, *filters)


def _tracking_gains(name: str, Kb: Any, n: int, T: float) -> tuple[Any, ...]:
    """Kb per component: positive and finite, with Kb·T below 2; ParameterError otherwise."""
    gains = vector(name, "Kb", Kb, n)
    for k in gains:
        if not np.all(np.isfinite(k)) or np.any(k <= 0.0):
            raise ParameterError(f"{name}: Kb must be positive and finite, got {Kb!r}")
        if np.any(k * T >= 2.0):
            raise ParameterError(
                f"{name}: Kb·dt must be below 2 (the back-calculation would oscillate and "
                f"grow), got Kb = {Kb!r} with dt = {T!r}"
            )
    return gains
