"""Quantizer: y = q · round(u / q), rounding half away from zero."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import count_members
from blocks.errors import ParameterError
from blocks.library.checks import finite_vector
from blocks.library.integrator import check_width
from blocks.library.registry import register


@register("quantizer")
class Quantizer(Block):
    """Rounds each component to a multiple of the interval q: y = q · round(u/q).

    round() takes the nearest whole number and rounds a half **away from zero** (MATLAB's
    ``round`` and Simulink's Quantizer; not numpy's half-to-even): with v = u/q,
    round(v) = sign(v) · (⌊|v|⌋ + 1 if |v| − ⌊|v|⌋ ≥ ½ else ⌊|v|⌋). The fraction
    |v| − ⌊|v|⌋ is exact in floating point, so values just below a half (0.49999999999999994)
    round down, which ⌊|v| + ½⌋ would not. The output keeps the sign of u (−0.2 with
    q = 1 gives −0.0); an infinite or NaN input gives NaN.

    Parameters
    ----------
    q
        Quantization interval, in the units of u: positive and finite, scalar or one per
        component (may be ``Members``).
    width
        Width of u and y.

    Example: ``Quantizer(0.5)`` maps 0.74 to 0.5, 0.75 to 1.0 and −0.25 to −0.5.
    """

    tunable_parameters = frozenset({"q"})

    def __init__(self, q: Any = 1.0, width: int = 1) -> None:
        self.q = q
        self.width = width
        name = "quantizer"
        n = check_width(name, width)
        self._q = finite_vector(name, "q", q, n)
        if any(np.any(x <= 0.0) for x in self._q):
            raise ParameterError(f"{name}: q must be positive, got {q!r}")
        super().__init__(inputs={"u": n}, outputs={"y": n})

    @property
    def members(self) -> int | None:
        return count_members(self.q)

    def output(self, t, state, inputs):
        return (tuple(_quantize(u, q) for u, q in zip(inputs[0], self._q, strict=True)),)


def _quantize(u: Any, q: Any) -> Any:
    v = u / q
    a = ops.fabs(v)
    fraction = a % 1.0  # exact; NaN for an infinite or NaN v (math.floor would raise)
    whole = a - fraction
    rounded = ops.where(fraction >= 0.5, whole + 1.0, whole)
    return ops.where(v < 0.0, -rounded, rounded) * q
