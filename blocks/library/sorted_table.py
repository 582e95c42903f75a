"""A sorted table looked up by its input: the segment of x, then its line or its value.

Shared by ``lookup_table`` (and ``lookup_1d``) and ``from_file``: breakpoints
b_0 < ... < b_{n−1}, values v_i and the slope of each segment s_i =
(v_{i+1} − v_i)/(b_{i+1} − b_i). Segment i holds for b_i ≤ x < b_{i+1}, the
first one below b_1 and the last, from b_{n−1} on, with the last slope; so
``linear`` is v_i + s_i·(x − b_i) (exactly v_i at x = b_i) and ``hold`` is v_i.

A short table is a chain of comparisons from the top down (one ``ops.where``
per breakpoint: what a few segments compile to fastest); a long one, one
binary search (``ops.search``) and a few ``ops.take`` of constant arrays
passed to the generated code as arguments, so its code and its compile time do
not depend on its length. Both pick the same segment and compute the same
expression of the same numbers, so they give the same bits; a run (not
traced) always searches.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops

#: Tables of at most this many breakpoints trace to a chain of comparisons; longer ones to
#: one binary search, whatever their length.
CHAIN = 16


class SortedTable:
    """Breakpoints and one or more columns of values, as numbers: each a vector (n,), or per
    member a matrix (members, n)."""

    def __init__(self, breakpoints: np.ndarray, columns: list[np.ndarray]) -> None:
        b = np.asarray(breakpoints, dtype=float)
        self._n = b.shape[-1]
        self._b = _constant(b)
        self._values = [np.asarray(v, dtype=float) for v in columns]
        # Segment i's slope, (v_{i+1} − v_i)/(b_{i+1} − b_i), the IEEE ops of the scalar code; the
        # last segment, from b_{n−1} on, keeps the last slope.
        slopes = [(v[..., 1:] - v[..., :-1]) / (b[..., 1:] - b[..., :-1]) for v in self._values]
        self._slopes = [np.concatenate([s, s[..., -1:]], axis=-1) for s in slopes]
        self._v = [_constant(v) for v in self._values]
        self._s = [_constant(s) for s in self._slopes]
        self._numbers = b

    def __len__(self) -> int:
        return self._n

    def segment(self, x: Any) -> Any:
        """The index of the segment of x (see the module doc)."""
        return ops.search(self._b, x)

    def linear(self, x: Any, column: int = 0, segment: Any = None) -> Any:
        """v_i + s_i·(x − b_i) on the segment i of x."""
        if self.chained(x):
            b = _components(self._numbers)
            v = _components(self._values[column])
            s = _components(self._slopes[column])
            y = v[-1] + s[-1] * (x - b[-1])
            for i in range(len(b) - 2, -1, -1):
                y = ops.where(x < b[i + 1], v[i] + s[i] * (x - b[i]), y)
            return y
        i = self.segment(x) if segment is None else segment
        return ops.take(self._v[column], i) + ops.take(self._s[column], i) * (
            x - ops.take(self._b, i)
        )

    def hold(self, x: Any, column: int = 0, segment: Any = None) -> Any:
        """v_i on the segment i of x (a zero-order hold of the samples)."""
        if self.chained(x):
            b = _components(self._numbers)
            v = _components(self._values[column])
            y = v[-1]
            for i in range(len(b) - 2, -1, -1):
                y = ops.where(x < b[i + 1], v[i], y)
            return y
        i = self.segment(x) if segment is None else segment
        return ops.take(self._v[column], i)

    def chained(self, x: Any) -> bool:
        """Whether a lookup of x is the chain of comparisons (traced, a short table)."""
        return ops.is_traced(x) and self._n <= CHAIN


def _constant(numbers: np.ndarray) -> ops.Array:
    """A constant vector: (n,) shared, or (members, n), one per member."""
    return ops.array(numbers, members=numbers.ndim == 2)


def _components(numbers: np.ndarray) -> tuple:
    """Each entry as a component: a float, or (members,) numbers."""
    if numbers.ndim == 2:
        return tuple(np.ascontiguousarray(numbers[:, i]) for i in range(numbers.shape[1]))
    return tuple(numbers.tolist())
