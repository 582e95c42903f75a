"""Modes of a linear system: poles, their natural frequency and damping, in s and in z.

A continuous pole ``s`` has natural frequency ωn = |s| (rad/s) and damping
ζ = −Re(s)/|s|. A discrete pole ``z`` of a system sampled every ``T`` seconds is
read through its equivalent continuous pole s = ln(z)/T (principal branch), the
pole whose exact sampling exp(sT) gives z back; its ωn and ζ are those of s.
This is what makes the modes of a block as written and as simulated comparable,
and what turns the closed-loop eigenvalues of the digital loop into s⁻¹.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Mode:
    """One pole and what it means in time.

    ``pole`` is s (rad/s) for a continuous system or z for a discrete one;
    ``s`` is the equivalent continuous pole (``pole`` itself when continuous,
    ln(z)/T when discrete; −inf for z = 0, a deadbeat mode); ``natural_frequency``
    is |s| in rad/s, ``damping`` is −Re(s)/|s| (1 for a real stable pole, −1 for a
    real unstable one), ``stable`` says Re(s) < 0, i.e. |z| < 1.
    """

    pole: complex
    s: complex
    natural_frequency: float
    damping: float
    stable: bool

    @property
    def magnitude(self) -> float:
        """|pole|: the distance to the origin (|z| for a discrete pole)."""
        return abs(self.pole)

    def to_json(self, discrete: bool) -> dict:
        """The mode as plain numbers (complex as [re, im]; inf as null)."""
        data = {
            "pole": _pair(self.pole),
            "s": _pair(self.s),
            "natural_frequency": _number(self.natural_frequency),
            "damping": _number(self.damping),
            "stable": self.stable,
        }
        if discrete:
            data["abs_z"] = abs(self.pole)
        return data


def continuous_mode(s: complex) -> Mode:
    """The mode of a continuous pole ``s`` (rad/s)."""
    s = complex(s)
    wn = abs(s)
    zeta = -s.real / wn if wn > 0 else -1.0 if s.real > 0 else 1.0
    return Mode(pole=s, s=s, natural_frequency=wn, damping=zeta, stable=s.real < 0)


def discrete_mode(z: complex, dt: float) -> Mode:
    """The mode of a discrete pole ``z`` of a system sampled every ``dt`` seconds."""
    z = complex(z)
    if z == 0:
        return Mode(
            pole=z, s=complex(-math.inf, 0.0), natural_frequency=math.inf, damping=1.0, stable=True
        )
    s = cmath.log(z) / dt
    mode = continuous_mode(s)
    return Mode(
        pole=z,
        s=s,
        natural_frequency=mode.natural_frequency,
        damping=mode.damping,
        stable=abs(z) < 1.0,
    )


def modes(poles: Iterable[complex], dt: float | None = None) -> list[Mode]:
    """The modes of ``poles``: continuous when ``dt`` is None, else discrete at ``dt`` (s).

    Sorted by natural frequency (as ``control.damp`` does), then by imaginary part.
    """
    if dt is None:
        found = [continuous_mode(p) for p in poles]
    else:
        found = [discrete_mode(p, dt) for p in poles]
    return sorted(found, key=lambda m: (m.natural_frequency, m.s.imag))


def clean(values: Iterable[complex], tol: float = 1e-12, floor: float = 0.0) -> list[complex]:
    """Complex numbers with round-off removed, for display and comparison.

    An imaginary part below ``tol`` relative to the value, and a real or
    imaginary part below the absolute ``floor``, become exactly zero (a double
    root computed in floating point splits by about sqrt(eps) of its scale).
    """
    out = []
    for v in np.asarray(list(values), dtype=complex):
        re, im = v.real, v.imag
        if abs(im) <= tol * max(1.0, abs(v)) or abs(im) <= floor:
            im = 0.0
        if abs(re) <= floor:
            re = 0.0
        out.append(complex(re, im))
    return out


def format_complex(value: complex, digits: int = 6) -> str:
    """``a``, ``a + bj`` or ``a - bj`` with ``digits`` significant digits."""
    if math.isinf(value.real) or math.isinf(value.imag):
        return "-inf" if value.real < 0 else "inf"
    if value.imag == 0:
        return f"{value.real:.{digits}g}"
    sign = "+" if value.imag > 0 else "-"
    return f"{value.real:.{digits}g} {sign} {abs(value.imag):.{digits}g}j"


def _pair(value: complex) -> list[float | None]:
    return [_number(value.real), _number(value.imag)]


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None
