"""2-D lookup table: bilinear interpolation on a grid, inputs clamped to the grid."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.errors import ParameterError
from blocks.library.integrator import check_width
from blocks.library.registry import register

#: The most breakpoints per axis and the most table entries (8 bytes each): a lookup is two
#: binary searches and the four entries of one cell, however large the grid.
MAX_BREAKPOINTS = 1_000_000
MAX_ENTRIES = 10_000_000
#: Grids of at most this many entries trace to the sum over every entry (n·m multiply-adds,
#: no search: what a small grid compiles to fastest); larger ones to the searches.
HATS = 16


@register("lookup_2d")
class Lookup2D(Block):
    """Bilinear interpolation y = f(u1, u2) of a table on a grid (r_i, c_j), clamped.

    u1 is clamped to [r_0, r_{n−1}] and u2 to [c_0, c_{m−1}] (the end values hold
    outside the grid); inside, in the cell r_i ≤ u1 ≤ r_{i+1}, c_j ≤ u2 ≤ c_{j+1}, with
    a = (u1 − r_i)/(r_{i+1} − r_i) and b = (u2 − c_j)/(c_{j+1} − c_j):

    y = (1−a)(1−b) T_ij + a(1−b) T_{i+1,j} + (1−a) b T_{i,j+1} + a b T_{i+1,j+1},

    so y = T_ij exactly on a grid point, as MATLAB's ``interp2`` and scipy's
    ``RegularGridInterpolator`` (linear). The cell is found by a binary search along each
    axis (``ops.search``), and the table is a constant array passed to the compiled code,
    so a grid of 1000 × 1000 compiles as fast as one of 2 × 2; y is computed as
    (0 + (1−a)·((1−b) T_ij + b T_{i,j+1})) + a·((1−b) T_{i+1,j} + b T_{i+1,j+1}), with
    1 − a computed as (r_{i+1} − u1)/(r_{i+1} − r_i). That is, to the bit, the sum
    Σ_i Σ_j T_ij w_i(u1) v_j(u2) over the piecewise-linear hat functions w_i, v_j of the
    axes, which a grid of at most 16 entries traces to (no search). The same table maps
    every pair (u1_k, u2_k) of components.

    Parameters
    ----------
    row_breakpoints
        r_0 < ... < r_{n−1}, the grid along u1, in its units: 2 to 1,000,000 strictly
        increasing finite numbers.
    column_breakpoints
        c_0 < ... < c_{m−1}, the grid along u2: 2 to 1,000,000 strictly increasing numbers.
    table
        T, n rows (one per row breakpoint) of m finite values (one per column
        breakpoint), in the units of y; n·m at most 10,000,000.
    width
        Width of u1, u2 and y.

    Example: ``Lookup2D([0, 1], [0, 10], [[0, 1], [2, 3]])`` maps (0.5, 5) to 1.5 and
    (2, −1) to 2 (clamped to the grid point (1, 0)).
    """

    def __init__(
        self,
        row_breakpoints: Any = (0.0, 1.0),
        column_breakpoints: Any = (0.0, 1.0),
        table: Any = ((0.0, 1.0), (1.0, 2.0)),
        width: int = 1,
    ) -> None:
        name = "lookup_2d"
        self.width = check_width(name, width)
        rows = _axis(name, "row_breakpoints", row_breakpoints)
        cols = _axis(name, "column_breakpoints", column_breakpoints)
        try:
            grid = np.asarray(table, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"{name}: table must be rows of numbers, got {table!r}") from None
        if grid.shape != (rows.size, cols.size):
            raise ParameterError(
                f"{name}: table must have {rows.size} rows of {cols.size} values (one per "
                f"row and column breakpoint), got shape {grid.shape}"
            )
        if grid.size > MAX_ENTRIES or not np.all(np.isfinite(grid)):
            raise ParameterError(f"{name}: table must hold at most {MAX_ENTRIES:,} finite numbers")
        self.row_breakpoints = rows.tolist()
        self.column_breakpoints = cols.tolist()
        self.table = grid.tolist()
        self._rows, self._cols = _Axis(rows), _Axis(cols)
        self._grid = ops.array(grid)
        super().__init__(inputs={"u1": width, "u2": width}, outputs={"y": width})

    def output(self, t, state, inputs):
        values = []
        small = self._grid.size <= HATS
        for x, y in zip(inputs[0], inputs[1], strict=True):
            if small and (ops.is_traced(x) or ops.is_traced(y)):
                values.append(self._hat_sum(x, y))
            else:
                values.append(self._cell(x, y))
        return (tuple(values),)

    def _hat_sum(self, x: Any, y: Any) -> Any:
        """Σ_i Σ_j T_ij w_i(x) v_j(y): every entry, no search (a small grid, traced)."""
        w = _hats(self.row_breakpoints, x)
        v = _hats(self.column_breakpoints, y)
        total = 0.0
        for wi, row in zip(w, self.table, strict=True):
            total = total + wi * sum(vj * tij for vj, tij in zip(v, row, strict=True))
        return total

    def _cell(self, x: Any, y: Any) -> Any:
        """The bilinear interpolation in the cell of (x, y): the hat sum's non-zero terms."""
        i, w_lo, w_hi = self._rows.weights(x)
        j, v_lo, v_hi = self._cols.weights(y)
        grid = self._grid
        low = v_lo * ops.take(grid, i, j) + v_hi * ops.take(grid, i, j, offset=(0, 1))
        high = v_lo * ops.take(grid, i, j, offset=(1, 0)) + v_hi * ops.take(
            grid, i, j, offset=(1, 1)
        )
        return (0.0 + w_lo * low) + w_hi * high


class _Axis:
    """One axis of the grid: its breakpoints and the widths of its cells, as constants."""

    def __init__(self, b: np.ndarray) -> None:
        self.first, self.last = float(b[0]), float(b[-1])
        self.lower = ops.array(b[:-1])  # the cells' lower ends: a search gives 0 .. n − 2
        self.b = ops.array(b)
        self.width = ops.array(b[1:] - b[:-1])

    def weights(self, u: Any) -> tuple[Any, Any, Any]:
        """The cell i of u clamped, and its hats there: (b_{i+1} − x)/d_i and (x − b_i)/d_i."""
        x = ops.clip(u, self.first, self.last)
        i = ops.search(self.lower, x)
        d = ops.take(self.width, i)
        return i, (ops.take(self.b, i, offset=(1,)) - x) / d, (x - ops.take(self.b, i)) / d


def _hats(b: list[float], u: Any) -> list[Any]:
    """The hat functions of breakpoints ``b`` at u clamped to [b_0, b_{n−1}]."""
    x = ops.clip(u, b[0], b[-1])
    n = len(b)
    rises = [(x - b[i - 1]) / (b[i] - b[i - 1]) for i in range(1, n)]  # w_i left of b_i
    falls = [(b[i + 1] - x) / (b[i + 1] - b[i]) for i in range(n - 1)]  # w_i right of b_i
    weights = [ops.clip(falls[0], 0.0, 1.0)]
    for i in range(1, n - 1):
        weights.append(ops.maximum(ops.minimum(rises[i - 1], falls[i]), 0.0))
    weights.append(ops.clip(rises[-1], 0.0, 1.0))
    return weights


def _axis(block: str, name: str, value: Any) -> np.ndarray:
    try:
        b = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{block}: {name} must be a list of numbers, got {value!r}") from None
    if b.ndim != 1 or not 2 <= b.size <= MAX_BREAKPOINTS:
        raise ParameterError(f"{block}: {name} must be a list of 2 to {MAX_BREAKPOINTS:,} numbers")
    if not np.all(np.isfinite(b)) or not np.all(np.diff(b) > 0.0):
        raise ParameterError(
            f"{block}: {name} must be strictly increasing finite numbers, got {value!r}"
        )
    return b
