"""A recorder's log: the rows it recorded, as single rows or as whole blocks of rows.

The interpreted loop and the generated Python append one row per hit,
``(k, c0, c1, ...)``; the compiled engine hands over a block of rows at a time,
as arrays. :meth:`RecordLog.to_array` joins both, in order, into the array the
results are made of.
"""

from __future__ import annotations

import numpy as np


class RecordLog:
    """The rows of one recorder, in tick order."""

    def __init__(self) -> None:
        self._pieces: list[list[tuple] | tuple[np.ndarray, np.ndarray]] = []
        self._rows: list[tuple] = []
        self._pieces.append(self._rows)
        self.append = self._rows.append

    def add_block(self, ticks: np.ndarray, rows: np.ndarray) -> None:
        """Rows at ``ticks``: ``rows`` is (T, n) for a single run, (N, T, n) for members."""
        if len(ticks):
            self._pieces.append((np.asarray(ticks, dtype=float), rows))
            self._rows = []
            self._pieces.append(self._rows)
            self.append = self._rows.append

    def compact(self, members: int | None) -> None:
        """Turn the rows appended so far into one array block (8 bytes a component, not a tuple)."""
        rows = self._rows
        if not rows:
            return
        array = _rows_array(rows, members)
        ticks = array[..., 0] if members is None else array[0, :, 0]
        self._pieces[-1] = (np.ascontiguousarray(ticks), array[..., 1:])
        self._rows = []
        self._pieces.append(self._rows)
        self.append = self._rows.append

    def drop_tick(self, k: int) -> None:
        """Remove the rows of tick ``k`` at the end (before that tick is run again)."""
        for piece in reversed(self._pieces):
            if isinstance(piece, list):
                while piece and piece[-1][0] == k:
                    piece.pop()
                if piece:
                    return
            else:
                ticks, rows = piece
                keep = int(np.searchsorted(ticks, k))
                if keep < len(ticks):
                    index = self._pieces.index(piece)
                    self._pieces[index] = (ticks[:keep], rows[..., :keep, :])
                if keep:
                    return

    def __len__(self) -> int:
        return sum(len(p) if isinstance(p, list) else len(p[0]) for p in self._pieces)

    def __bool__(self) -> bool:
        return len(self) > 0

    def __getitem__(self, i: int) -> tuple:
        """Row ``i`` as ``(k, c0, c1, ...)`` (tests and tools read single rows)."""
        if i < 0:
            i += len(self)
        for piece in self._pieces:
            n = len(piece) if isinstance(piece, list) else len(piece[0])
            if i < n:
                if isinstance(piece, list):
                    return piece[i]
                ticks, rows = piece
                return (ticks[i], *rows[..., i, :].T) if rows.ndim == 3 else (ticks[i], *rows[i])
            i -= n
        raise IndexError("row index out of range")

    def columns(self, members: int | None, n_components: int) -> tuple[np.ndarray, np.ndarray]:
        """The ticks (T,) and the components, (T, n) or (N, T, n), copied only to join pieces."""
        pieces = [p for p in self._pieces if not isinstance(p, list) or p]
        if len(pieces) == 1 and not isinstance(pieces[0], list):
            ticks, rows = pieces[0]
            return ticks, rows
        data = self.to_array(members, n_components)
        ticks = data[..., 0] if members is None else data[0, :, 0]
        return np.ascontiguousarray(ticks), data[..., 1:]

    def to_array(self, members: int | None, n_components: int) -> np.ndarray:
        """All rows as (T, 1 + n) for a single run, or (N, T, 1 + n) for members."""
        parts = []
        for piece in self._pieces:
            if isinstance(piece, list):
                if piece:
                    parts.append(_rows_array(piece, members))
            else:
                ticks, rows = piece
                if members is None:
                    parts.append(np.column_stack([ticks, rows.reshape(len(ticks), -1)]))
                else:
                    tick_column = np.broadcast_to(ticks[None, :, None], (members, len(ticks), 1))
                    parts.append(np.concatenate([tick_column, rows], axis=2))
        if not parts:
            shape = (0, 1 + n_components) if members is None else (members, 0, 1 + n_components)
            return np.zeros(shape)
        return np.concatenate(parts, axis=0 if members is None else 1)


def _rows_array(rows: list[tuple], members: int | None) -> np.ndarray:
    if members is None:
        return np.asarray(rows, dtype=float)
    out = np.empty((members, len(rows), len(rows[0])))
    for j, row in enumerate(rows):
        for i, comp in enumerate(row):
            out[:, j, i] = comp
    return out
