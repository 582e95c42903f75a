"""1-D lookup table: piecewise-linear interpolation y = f(u) on breakpoints."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import Members, count_members
from blocks.errors import ParameterError
from blocks.library.integrator import check_width
from blocks.library.registry import register
from blocks.library.sorted_table import SortedTable

#: The most breakpoints a table may have: its arrays take 24 bytes a breakpoint (breakpoints,
#: values, slopes), and a lookup is one binary search, however long the table.
MAX_BREAKPOINTS = 10_000_000

EXTRAPOLATIONS = ("clip", "linear")


@register("lookup_table")
class LookupTable(Block):
    """Piecewise-linear interpolation, y = f(u), of a table (b_i, v_i), component by component.

    For b_i ≤ u < b_{i+1}: y = v_i + (v_{i+1} − v_i)/(b_{i+1} − b_i) · (u − b_i), so that
    y = v_i exactly at u = b_i. Outside [b_0, b_{n−1}], ``clip`` holds the end values
    (y = v_0 below, v_{n−1} above) and ``linear`` extends the first and the last segment.
    The same table maps every component of u. The segment is found by one binary search
    (``ops.search``; a table of at most 16 breakpoints is a chain of comparisons), and
    the table is three constant arrays passed to the compiled code, so a table of
    100,000 breakpoints compiles as fast as one of 3 and costs O(log n) per lookup.

    Parameters
    ----------
    breakpoints
        b_0 < b_1 < ... < b_{n−1}, in the units of u: 2 to 10,000,000 strictly increasing
        finite numbers (may be ``Members``, one table per member).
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
                f"{name}: breakpoints must have 2 to {MAX_BREAKPOINTS:,} entries, got {n:,}"
            )
        if _length(name, "values", values) != n:
            raise ParameterError(
                f"{name}: values must have one entry per breakpoint ({n}), got "
                f"{_length(name, 'values', values)}"
            )
        b = _numbers(name, "breakpoints", breakpoints, n)
        v = _numbers(name, "values", values, n)
        if not (np.all(np.isfinite(b)) and np.all(np.isfinite(v))):
            raise ParameterError(f"{name}: breakpoints and values must be finite")
        if not np.all(b[..., 1:] > b[..., :-1]):
            raise ParameterError(
                f"{name}: breakpoints must be strictly increasing, got {_shorten(breakpoints)}"
            )
        self._table = SortedTable(b, [v])
        self._b = b
        super().__init__(inputs={"u": width}, outputs={"y": width})

    @property
    def members(self) -> int | None:
        return count_members(self.breakpoints, self.values)

    def output(self, t, state, inputs):
        return (tuple(self._lookup(u) for u in inputs[0]),)

    def _lookup(self, u):
        if self.extrapolation == "clip":
            first, last = _end(self._b, 0), _end(self._b, -1)
            u = ops.clip(u, first, last)
        return self._table.linear(u)


@register("lookup_1d")
class Lookup1D(LookupTable):
    __doc__ = (
        "The ``lookup_table`` block under the name that pairs with ``lookup_2d`` (Simulink's "
        "1-D Lookup Table).\n\n    " + (LookupTable.__doc__ or "")
    )


def _numbers(block: str, name: str, value: Any, n: int) -> np.ndarray:
    """A table parameter as numbers: (n,), or (members, n) for ``Members`` of tables."""
    try:
        numbers = np.asarray(value.array() if isinstance(value, Members) else value, dtype=float)
    except (TypeError, ValueError):
        numbers = None
    expected = 2 if isinstance(value, Members) else 1
    if numbers is None or numbers.ndim != expected or numbers.shape[-1] != n:
        raise ParameterError(
            f"{block}: {name} must be {n} numbers (for each member), got {_shorten(value)}"
        )
    return numbers


def _end(b: np.ndarray, i: int) -> Any:
    """The first (i = 0) or last (−1) breakpoint: a float, or one per member."""
    return float(b[i]) if b.ndim == 1 else np.ascontiguousarray(b[:, i])


def _shorten(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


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
