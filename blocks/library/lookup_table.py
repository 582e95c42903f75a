"""1-D lookup table: piecewise-linear interpolation y = f(u) on breakpoints."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import Members, count_members
from blocks.errors import ParameterError
from blocks.library.integrator import check_width, vector
from blocks.library.registry import register

#: The most breakpoints a table may have. The table is a chain of comparisons, one select
#: per breakpoint and component, and each select is a branch in the compiled tick loop:
#: numba's compile time grows with the square of their number (on the 2-core development
#: machine about 4 s for 100 breakpoints, 21 s for 300, 60 s for 450).
MAX_BREAKPOINTS = 256

EXTRAPOLATIONS = ("clip", "linear")


@register("lookup_table")
class LookupTable(Block):
    """Piecewise-linear interpolation, y = f(u), of a table (b_i, v_i), component by component.

    For b_i ≤ u < b_{i+1}: y = v_i + (v_{i+1} − v_i)/(b_{i+1} − b_i) · (u − b_i), so that
    y = v_i exactly at u = b_i. Outside [b_0, b_{n−1}], ``clip`` holds the end values
    (y = v_0 below, v_{n−1} above) and ``linear`` extends the first and the last segment.
    The same table maps every component of u; the breakpoints are found by a chain of
    comparisons (``ops.where``), so the block traces and compiles.

    Parameters
    ----------
    breakpoints
        b_0 < b_1 < ... < b_{n−1}, in the units of u: 2 to 256 strictly increasing
        finite numbers (may be ``Members``, one table per member); resample a longer
        table (each breakpoint is a branch of the compiled code).
    values
        v_0, ..., v_{n−1}, in the units of y: one finite number per breakpoint
        (may be ``Members``).
    extrapolation
        ``clip`` (hold the end values, default) or ``linear``.
    width
        Width of u and y.

    Example: ``LookupTable([0, 1, 2], [0, 10, 15])`` maps 0.5 to 5, 1.5 to 12.5 and 3 to 15
    (20 with ``extrapolation="linear"``).
    """

    def __init__(
        self,
        breakpoints: Any = (0.0, 1.0),
        values: Any = (0.0, 1.0),
        extrapolation: str = "clip",
        width: int = 1,
    ) -> None:
        self.breakpoints = breakpoints
        self.values = values
        self.extrapolation = extrapolation
        self.width = width
        name = "lookup_table"
        check_width(name, width)
        if extrapolation not in EXTRAPOLATIONS:
            raise ParameterError(
                f"{name}: extrapolation must be clip or linear, got {extrapolation!r}"
            )
        n = _length(name, "breakpoints", breakpoints)
        if not 2 <= n <= MAX_BREAKPOINTS:
            raise ParameterError(
                f"{name}: breakpoints must have 2 to {MAX_BREAKPOINTS} entries, got {n}"
            )
        if _length(name, "values", values) != n:
            raise ParameterError(
                f"{name}: values must have one entry per breakpoint ({n}), got "
                f"{_length(name, 'values', values)}"
            )
        b = vector(name, "breakpoints", breakpoints, n)
        v = vector(name, "values", values, n)
        if not all(np.all(np.isfinite(x)) for x in (*b, *v)):
            raise ParameterError(f"{name}: breakpoints and values must be finite")
        if not all(np.all(b[i + 1] > b[i]) for i in range(n - 1)):
            raise ParameterError(
                f"{name}: breakpoints must be strictly increasing, got {breakpoints!r}"
            )
        slopes = tuple((v[i + 1] - v[i]) / (b[i + 1] - b[i]) for i in range(n - 1))
        # Segment i holds for b_i <= u < b_{i+1}; the last one, for u >= b_{n-1}, starts at
        # (b_{n-1}, v_{n-1}) with the last slope (linear) or never leaves it (clip).
        last = (b[-1], v[-1], slopes[-1])
        self._segments = (*zip(b[:-1], v[:-1], slopes, strict=True), last)
        self._b = b
        super().__init__(inputs={"u": width}, outputs={"y": width})

    @property
    def members(self) -> int | None:
        return count_members(self.breakpoints, self.values)

    def output(self, t, state, inputs):
        return (tuple(self._lookup(u) for u in inputs[0]),)

    def _lookup(self, u):
        b = self._b
        x = ops.clip(u, b[0], b[-1]) if self.extrapolation == "clip" else u
        # Each segment's line, then one select per breakpoint from the top down: a chain of
        # n − 1 selects (each a branch in compiled code), the fewest a traced search needs.
        start, value, slope = self._segments[-1]
        y = value + slope * (x - start)
        for i in range(len(self._segments) - 2, -1, -1):
            start, value, slope = self._segments[i]
            y = ops.where(x < b[i + 1], value + slope * (x - start), y)
        return y


@register("lookup_1d")
class Lookup1D(LookupTable):
    __doc__ = (
        "The ``lookup_table`` block under the name that pairs with ``lookup_2d`` (Simulink's "
        "1-D Lookup Table).\n\n    " + (LookupTable.__doc__ or "")
    )


def _length(block: str, name: str, value: Any) -> int:
    """How many entries a table parameter (or each member of it) has."""
    sample = value.values[0] if isinstance(value, Members) else value
    try:
        arr = np.asarray(sample, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{block}: {name} must be a list of numbers, got {value!r}") from None
    if arr.ndim != 1:
        raise ParameterError(f"{block}: {name} must be a list of numbers, got {value!r}")
    return arr.shape[0]
