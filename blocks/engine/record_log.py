"""A recorder's log: the rows it recorded, as single rows or as whole blocks of rows.

The interpreted loop and the generated Python append one row per hit,
``(k, c0, c1, ...)``; the compiled engine hands over a block of rows at a time,
as arrays. :meth:`RecordLog.columns` joins both, in order, into the arrays the
results are made of.

Memory stays bounded whatever the duration: rows are packed into arrays every
chunk of ticks (8 bytes a component), and once a log holds more than its memory
budget (``$BLOCKS_RECORD_MEMORY_MB``, default 256 MiB a recorder) its arrays go
to an anonymous temporary file, which the results then read as memory maps.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

#: Bytes of packed rows a log keeps in memory before it spills them to a temporary file.
DEFAULT_BUDGET = 256 * 2**20


def memory_budget() -> int:
    """The in-memory budget of one log, bytes ($BLOCKS_RECORD_MEMORY_MB, else 256 MiB)."""
    configured = os.environ.get("BLOCKS_RECORD_MEMORY_MB", "")
    try:
        return max(0, int(float(configured) * 2**20)) if configured else DEFAULT_BUDGET
    except ValueError:
        return DEFAULT_BUDGET


class _Spill:
    """Rows on disk: ticks and components appended in tick order, read back as memory maps.

    Members rows are stored tick-major, (T, N, n), so that appending stays sequential;
    they are handed back as a (N, T, n) view.
    """

    def __init__(self) -> None:
        # Anonymous files (unlinked at once), open as long as the log and its memory maps.
        self.ticks = tempfile.TemporaryFile(prefix="blocks-record-")  # noqa: SIM115
        self.rows = tempfile.TemporaryFile(prefix="blocks-record-")  # noqa: SIM115
        self.count = 0
        self.shape: tuple[int, ...] | None = None  # of one tick's row: (n,) or (N, n)

    def append(self, ticks: np.ndarray, rows: np.ndarray) -> None:
        tick_major = rows if rows.ndim == 2 else rows.transpose(1, 0, 2)
        if self.shape is None:
            self.shape = tick_major.shape[1:]
        self.ticks.write(np.ascontiguousarray(ticks, dtype=float).tobytes())
        self.rows.write(np.ascontiguousarray(tick_major, dtype=float).tobytes())
        self.count += len(ticks)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        for f in (self.ticks, self.rows):
            f.flush()
        ticks = np.memmap(self.ticks, dtype=float, mode="r", shape=(self.count,))
        rows = np.memmap(self.rows, dtype=float, mode="r", shape=(self.count, *self.shape))
        return ticks, (rows if rows.ndim == 2 else rows.transpose(1, 0, 2))


class RecordLog:
    """The rows of one recorder, in tick order."""

    def __init__(self, budget: int | None = None) -> None:
        self._pieces: list[list[tuple] | tuple[np.ndarray, np.ndarray]] = []
        self._rows: list[tuple] = []
        self._pieces.append(self._rows)
        self.append = self._rows.append
        self._budget = memory_budget() if budget is None else budget
        self._spill: _Spill | None = None

    def add_block(self, ticks: np.ndarray, rows: np.ndarray) -> None:
        """Rows at ``ticks``: ``rows`` is (T, n) for a single run, (N, T, n) for members."""
        if len(ticks):
            self._pieces.append((np.asarray(ticks, dtype=float), rows))
            self._rows = []
            self._pieces.append(self._rows)
            self.append = self._rows.append

    def compact(self, members: int | None) -> None:
        """Turn every row appended so far into array blocks (8 bytes a component, not a tuple),
        and move them to the temporary file once the log is over its memory budget."""
        pieces: list = []
        for piece in self._pieces:
            if isinstance(piece, list):
                if piece:
                    array = _rows_array(piece, members)
                    ticks = array[..., 0] if members is None else array[0, :, 0]
                    pieces.append((np.ascontiguousarray(ticks), array[..., 1:]))
            else:
                pieces.append(piece)
        in_memory = sum(rows.nbytes for _, rows in pieces)
        if self._spill is None and in_memory > self._budget:
            self._spill = _Spill()
        if self._spill is not None:
            for ticks, rows in pieces:
                self._spill.append(ticks, rows)
            pieces = []
        self._rows = []
        self._pieces = [*pieces, self._rows]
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
        if self._spill is not None:  # everything to the file, read back as memory maps
            self.compact(members)
            if self._spill.count == 0:
                return np.zeros(0), _empty(members, n_components)
            return self._spill.arrays()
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


def _empty(members: int | None, n: int) -> np.ndarray:
    return np.zeros((0, n) if members is None else (members, 0, n))


def _rows_array(rows: list[tuple], members: int | None) -> np.ndarray:
    if members is None:
        return np.asarray(rows, dtype=float)
    out = np.empty((members, len(rows), len(rows[0])))
    for j, row in enumerate(rows):
        for i, comp in enumerate(row):
            out[:, j, i] = comp
    return out
