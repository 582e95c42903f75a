"""Noise source: Gaussian white noise held over a sample period (band-limited white noise)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import Members, count_members
from blocks.errors import ParameterError
from blocks.library.integrator import check_period, check_width, vector
from blocks.library.registry import register

#: L'Ecuyer's (1988) combined multiplicative congruential generator: two MLCGs
#: x ← a·x mod m, of prime moduli, with primitive multipliers (periods m − 1 each).
M1, A1 = 2147483563.0, 40014.0
M2, A2 = 2147483399.0, 40692.0
#: The default seed, Simulink's.
DEFAULT_SEED = 23341
_MASK64 = (1 << 64) - 1


def _splitmix64(value: int) -> int:
    """One output of Vigna's splitmix64 from state ``value``: a 64-bit hash, for seeding."""
    z = (value + 0x9E3779B97F4A7C15) & _MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    return z ^ (z >> 31)


def seed_state(seed: int, component: int) -> tuple[int, int]:
    """The generator's initial (x1, x2) for ``seed`` and output ``component``.

    Both are hashed from (seed, component) with splitmix64, so nearby seeds and the
    components of one block start at unrelated points of the cycle; x1 ∈ [1, M1 − 1],
    x2 ∈ [1, M2 − 1] (0 is the MLCGs' fixed point and never used).
    """
    h = _splitmix64((seed & _MASK64) ^ _splitmix64(component))
    return 1 + h % (int(M1) - 1), 1 + _splitmix64(h) % (int(M2) - 1)


def _step(x1: Any, x2: Any) -> tuple[Any, Any]:
    """One step of both MLCGs; a·x < 2^47 < 2^53, so the float product and ``%`` are exact."""
    return (A1 * x1) % M1, (A2 * x2) % M2


def _uniform(x1: Any, x2: Any) -> Any:
    """The combined generator's uniform in (0, 1): z = x1 − x2 mod (M1 − 1) in [1, M1 − 1], z/M1."""
    z = x1 - x2
    return ops.where(z < 1.0, z + (M1 - 1.0), z) / M1


def _check_seed(block: str, seed: Any) -> list[int]:
    """The seed(s) as Python ints (one per member); ParameterError naming ``block`` otherwise."""
    values = seed.values if isinstance(seed, Members) else [seed]
    out = []
    for s in values:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)):
            if isinstance(s, float) and s.is_integer():
                out.append(int(s))
                continue
            raise ParameterError(f"{block}: seed must be an integer, got {seed!r}")
        out.append(int(s))
    return out


@register("noise")
class Noise(Block):
    """Gaussian white noise, a new sample every dt seconds held in between, in every component.

    At each hit y = mean + √variance · g with g a standard normal sample; between hits the
    output holds (a zero-order hold, as Simulink's Random Number and Band-Limited White
    Noise). Give the spread as ``variance`` (of each sample, in (signal unit)²) or as
    ``power``, the height of the noise's power spectral density in (signal unit)²/Hz as in
    Simulink's Band-Limited White Noise: variance = power/dt, so that the held samples
    approximate continuous white noise of that intensity for dt well below the system's
    time constants. Neither: variance 1; both: refused.

    The generator is L'Ecuyer's (1988) combined multiplicative congruential generator,
    x1 ← 40014·x1 mod 2147483563, x2 ← 40692·x2 mod 2147483399, u = ((x1 − x2) mod
    2147483562)/2147483563 ∈ (0, 1) (zero mapped to 2147483562), of period
    (m1 − 1)(m2 − 1)/2 ≈ 2.3·10¹⁸; each sample takes two steps and the Box–Muller
    transform g = √(−2 ln u1)·cos(2π u2) (one normal per pair). Its state (x1, x2 per
    component) is the block's discrete state, as floats: every product is below 2^53, so
    float64 arithmetic is exact and the same integers come out of an interpreted run, a
    members run (numpy arrays) and the traced, generated or numba-compiled program. That is
    why it is not numpy's ``Generator``: that one keeps its state outside the run, cannot be
    traced, and would not give the same bits in every engine. Components and seeds start at
    points of the cycle hashed from (seed, component) with splitmix64, so their streams
    differ.

    Parameters
    ----------
    mean
        Mean of y, in the signal's unit: scalar or one per component (may be ``Members``).
    variance
        Variance of each sample, (signal unit)², non-negative: scalar or one per component
        (may be ``Members``). Leave out when ``power`` is given.
    power
        Noise power, the PSD height in (signal unit)²/Hz, non-negative: variance = power/dt.
        Leave out when ``variance`` is given.
    dt
        Sample period, s: a new sample every dt, held in between.
    seed
        Integer seed of the generator (may be ``Members``, one per member); each component
        gets its own stream from it.
    width
        Port width; the components are independent.

    Example: ``Noise(power=0.01, dt=0.001)`` gives samples of variance 10 (standard
    deviation √10 ≈ 3.16) every 1 ms.
    """

    def __init__(
        self,
        mean: Any = 0.0,
        variance: Any = None,
        power: Any = None,
        dt: float = 0.01,
        seed: Any = DEFAULT_SEED,
        width: int = 1,
    ) -> None:
        self.mean = mean
        self.variance = variance
        self.power = power
        self.dt = dt
        self.seed = seed
        self.width = width
        name = "noise"
        n = check_width(name, width)
        T = check_period(name, dt)
        if variance is not None and power is not None:
            raise ParameterError(f"{name}: give variance or power (variance = power/dt), not both")
        spread, label = (power, "power") if power is not None else (variance, "variance")
        spread = 1.0 if spread is None else spread
        self._mean = vector(name, "mean", mean, n)
        values = vector(name, label, spread, n)
        for v in values:
            if not np.all(np.isfinite(v)) or np.any(v < 0.0):
                raise ParameterError(
                    f"{name}: {label} must be finite and non-negative, got {spread!r}"
                )
        if not all(np.all(np.isfinite(m)) for m in self._mean):
            raise ParameterError(f"{name}: mean must be finite, got {mean!r}")
        if label == "power":
            values = tuple(v / T for v in values)
        self._sigma = tuple(
            np.sqrt(v) if isinstance(v, np.ndarray) else math.sqrt(v) for v in values
        )
        seeds = _check_seed(name, seed)
        self._x0 = []
        for i in range(n):
            pairs = [seed_state(s, i) for s in seeds]
            if isinstance(seed, Members):
                self._x0 += [
                    np.array([float(p[0]) for p in pairs]),
                    np.array([float(p[1]) for p in pairs]),
                ]
            else:
                self._x0 += [float(pairs[0][0]), float(pairs[0][1])]
        super().__init__(outputs={"y": n}, feedthrough=False, sample_time=dt)

    @property
    def members(self) -> int | None:
        return count_members(self.mean, self.variance, self.power, self.seed)

    def initial_state(self) -> tuple:
        """(x1, x2) of the generator per component, floats holding integers."""
        return tuple(self._x0)

    def output(self, t, state, inputs):
        values = []
        for i in range(self.width):
            x1, x2 = state[2 * i], state[2 * i + 1]
            u1 = _uniform(x1, x2)
            u2 = _uniform(*_step(x1, x2))
            g = ops.sqrt(-2.0 * ops.log(u1)) * ops.cos(2.0 * math.pi * u2)
            values.append(self._mean[i] + self._sigma[i] * g)
        return (tuple(values),)

    def update(self, t, state, inputs):
        new = []
        for i in range(self.width):
            new += _step(*_step(state[2 * i], state[2 * i + 1]))
        return tuple(new)
