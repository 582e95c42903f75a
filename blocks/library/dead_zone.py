"""Dead zone: zero output inside [lower, upper], the input shifted by the edge outside."""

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


@register("dead_zone")
class DeadZone(Block):
    """A dead zone (Simulink's Dead Zone): y = 0 inside [lower, upper], u minus the edge outside.

    Per component:

    * y = u − upper for u > upper,
    * y = 0 for lower ≤ u ≤ upper,
    * y = u − lower for u < lower,

    a continuous, piecewise-linear map of slope 1 outside the zone.

    Parameters
    ----------
    lower
        Start of the dead zone, in the units of u: scalar or one per component
        (may be ``Members``).
    upper
        End of the dead zone, not below ``lower`` (may be ``Members``).
    width
        Width of u and y.

    Example: ``DeadZone(-0.5, 0.5)`` maps 0.3 to 0, 1.25 to 0.75 and −2 to −1.5.
    """

    tunable_parameters = frozenset({"lower", "upper"})

    def __init__(self, lower: Any = -0.5, upper: Any = 0.5, width: int = 1) -> None:
        self.lower = lower
        self.upper = upper
        self.width = width
        name = "dead_zone"
        n = check_width(name, width)
        self._lo = finite_vector(name, "lower", lower, n)
        self._hi = finite_vector(name, "upper", upper, n)
        if any(np.any(lo > hi) for lo, hi in zip(self._lo, self._hi, strict=True)):
            raise ParameterError(f"{name}: lower {lower!r} exceeds upper {upper!r}")
        super().__init__(inputs={"u": n}, outputs={"y": n})

    @property
    def members(self) -> int | None:
        return count_members(self.lower, self.upper)

    def output(self, t, state, inputs):
        parts = zip(inputs[0], self._lo, self._hi, strict=True)
        return (
            tuple(ops.where(u > hi, u - hi, ops.where(u < lo, u - lo, 0.0)) for u, lo, hi in parts),
        )
