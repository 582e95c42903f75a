"""Gain: y = K u, for a scalar or a matrix K."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import Members, coefficient, count_members, matrix_coefficients
from blocks.errors import ParameterError
from blocks.library.registry import register


@register("gain")
class Gain(Block):
    """A static gain, y = K u.

    Parameters
    ----------
    K
        The gain: a scalar (K·I, of size ``width``) or a matrix of shape
        (outputs, inputs); may be ``Members`` for one gain per member.
    width
        Input and output width when K is a scalar; ignored for a matrix.

    Example: ``Gain([[1, 0], [0, 2]])`` maps u = (u0, u1) to (u0, 2 u1).
    """

    tunable_parameters = frozenset({"K"})

    def __init__(self, K: Any = 1.0, width: int = 1) -> None:
        self.K = K
        self.width = width
        sample = np.asarray(K.values[0] if isinstance(K, Members) else K, dtype=float)
        if sample.ndim == 0:
            rows = cols = width
            self._scalar = True
        elif sample.ndim == 2:
            rows, cols = sample.shape
            self._scalar = False
        else:
            raise ParameterError(f"gain: K must be a scalar or a matrix, got shape {sample.shape}")
        # A scalar gain stays one coefficient (a K·I of a wide port would be width² numbers).
        self._k = coefficient(K) if self._scalar else None
        self._K = None if self._scalar else _matrix(K, rows, cols)
        super().__init__(inputs={"u": cols}, outputs={"y": rows})

    @property
    def members(self) -> int | None:
        return count_members(self.K)

    def output(self, t, state, inputs):
        (u,) = inputs
        if self._scalar:  # y_i = K u_i alone: a NaN in u_j must not reach y_i through 0 * NaN
            k = self._k
            return (tuple(k * x for x in u),)
        return (tuple(self._K @ ops.array(u)),)  # y_i = K_i0 u_0 + K_i1 u_1 + ..., in order


def _matrix(K: Any, rows: int, cols: int) -> ops.Array:
    """K as a constant matrix: shared, or one per member."""
    entries = matrix_coefficients(K, rows, cols)
    if isinstance(K, Members):
        data = np.array([[np.broadcast_to(e, (len(K),)) for e in row] for row in entries])
        return ops.array(np.moveaxis(data, -1, 0), members=True)
    return ops.array(np.array(entries, dtype=float))
