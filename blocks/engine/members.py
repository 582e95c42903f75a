"""Per-member parameter values: many parameter sets in one run.

A parameter given as ``Members([v0, v1, ...])`` takes value ``v_i`` in member i.
Blocks turn such a value into components that are numpy arrays with one entry
per member (see :mod:`blocks.engine.backend`); a plain value is shared by all
members and stays a float.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from blocks.errors import ParameterError


class Members:
    """The values of one parameter across the members of a run, in member order."""

    def __init__(self, values: Iterable[Any]) -> None:
        self.values = list(values)
        if not self.values:
            raise ParameterError("Members() needs at least one value")

    def __len__(self) -> int:
        return len(self.values)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Members) and _equal(self.values, other.values)

    def __repr__(self) -> str:
        return f"Members({self.values!r})"

    def array(self) -> np.ndarray:
        """The values stacked along a leading member axis."""
        return np.asarray(self.values, dtype=float)


def _equal(a: Sequence[Any], b: Sequence[Any]) -> bool:
    if len(a) != len(b):
        return False
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a, b, strict=True))


def count_members(*values: Any) -> int | None:
    """The member count shared by the ``Members`` among ``values``, or None if there are none."""
    counts = {len(v) for v in values if isinstance(v, Members)}
    if len(counts) > 1:
        raise ParameterError(f"parameters disagree on the number of members: {sorted(counts)}")
    return counts.pop() if counts else None


def coefficient(value: Any) -> Any:
    """A scalar parameter as a component: a float, or an array over members."""
    if isinstance(value, Members):
        arr = value.array()
        if arr.ndim != 1:
            raise ParameterError(f"expected one scalar per member, got shape {arr.shape[1:]}")
        return arr
    return float(value)


def components(value: Any, width: int) -> tuple[Any, ...]:
    """A vector parameter of ``width`` entries as components (a scalar broadcasts)."""
    if isinstance(value, Members):
        arr = value.array()
        if arr.ndim == 1:
            arr = np.repeat(arr[:, None], width, axis=1)
        if arr.shape[1:] != (width,):
            raise ParameterError(f"expected {width} values per member, got shape {arr.shape[1:]}")
        return tuple(np.ascontiguousarray(arr[:, i]) for i in range(width))
    arr = np.asarray(value, dtype=float)
    arr = np.full(width, float(arr)) if arr.ndim == 0 else arr.reshape(-1)
    if arr.shape != (width,):
        raise ParameterError(f"expected {width} values, got {arr.size}")
    return tuple(float(x) for x in arr)


def matrix_coefficients(value: Any, rows: int, cols: int) -> list[list[Any]]:
    """A matrix parameter as nested lists of coefficients; a scalar means scalar times identity."""
    if isinstance(value, Members):
        arr = value.array()
        if arr.ndim == 1:
            arr = arr[:, None, None] * np.eye(rows, cols)[None]
        if arr.shape[1:] != (rows, cols):
            raise ParameterError(f"expected a {rows}x{cols} matrix per member, got {arr.shape[1:]}")
        return [[np.ascontiguousarray(arr[:, i, j]) for j in range(cols)] for i in range(rows)]
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(rows, cols)
    if arr.shape != (rows, cols):
        raise ParameterError(f"expected a {rows}x{cols} matrix, got shape {arr.shape}")
    return [[float(arr[i, j]) for j in range(cols)] for i in range(rows)]
