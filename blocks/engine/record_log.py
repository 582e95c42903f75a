"""A recorder's log: the rows it recorded, as single rows or as whole blocks of rows.

The interpreted loop and the generated Python append one row per hit,
``(k, c0, c1, ...)``; the compiled engine hands over a block of rows at a time,
as arrays. :meth:`RecordLog.columns` joins both, in order, into the arrays the
results are made of: the times (s) and the components.

Memory stays bounded whatever the duration: rows are packed into arrays every
chunk of ticks (8 bytes a component), and go to disk as a
:class:`~blocks.engine.results_rows.RowStream`: at once when the log streams into
a results folder being written (``blocks run``), else once a log holds more than
its memory budget (``$BLOCKS_RECORD_MEMORY_MB``, default 256 MiB a recorder), to
anonymous temporary files. The results then read them as memory maps.

A log may instead hand its rows on (``consume``): each compaction passes the rows
packed since the last one to a function and keeps none, so that what a run keeps
of them (a running maximum, a final value) is up to that function, and memory is
one chunk of ticks whatever the duration.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from blocks.engine.results_rows import RowStream

#: What a handing-on log calls with each block of rows: the times (s, shape (T,)) and the
#: components ((T, n) for a single run, (N, T, n) for members), in tick order, each row once.
Consumer = Callable[[np.ndarray, np.ndarray], None]

#: Bytes of packed rows a log keeps in memory before it spills them to a temporary file.
DEFAULT_BUDGET = 256 * 2**20


def memory_budget() -> int:
    """The in-memory budget of one log, bytes ($BLOCKS_RECORD_MEMORY_MB, else 256 MiB)."""
    configured = os.environ.get("BLOCKS_RECORD_MEMORY_MB", "")
    try:
        return max(0, int(float(configured) * 2**20)) if configured else DEFAULT_BUDGET
    except ValueError:
        return DEFAULT_BUDGET


class RecordLog:
    """The rows of one recorder, in tick order.

    ``step`` is the tick in seconds (times are ``k * step``). With ``stream``, every
    compacted row goes to its files at once (the log of a run written into a
    results folder as it goes); with ``consume``, to that function (see the
    module's docstring), and the log ends with no rows; else rows stay in memory
    up to ``budget`` bytes.
    """

    def __init__(
        self,
        budget: int | None = None,
        *,
        step: float = 1.0,
        stream: RowStream | None = None,
        consume: Consumer | None = None,
    ) -> None:
        if stream is not None and consume is not None:
            raise ValueError("a log either streams its rows to files or hands them on")
        self._pieces: list[list[tuple] | tuple[np.ndarray, np.ndarray]] = []
        self._rows: list[tuple] = []
        self._pieces.append(self._rows)
        self.append = self._rows.append
        self._step = step
        self._stream = stream
        self._budget = 0 if stream is not None else memory_budget() if budget is None else budget
        self._broken: OSError | None = None
        self._consume = consume
        self._consumed = 0  # rows handed on

    @property
    def stream(self) -> RowStream | None:
        """Where the rows go on disk (None while they are all in memory)."""
        return self._stream

    def add_block(self, ticks: np.ndarray, rows: np.ndarray) -> None:
        """Rows at ``ticks``: ``rows`` is (T, n) for a single run, (N, T, n) for members."""
        if len(ticks):
            self._pieces.append((np.asarray(ticks, dtype=float), rows))
            self._rows = []
            self._pieces.append(self._rows)
            self.append = self._rows.append

    def compact(self, members: int | None) -> None:
        """Turn every row appended so far into array blocks (8 bytes a component, not a tuple),
        and move them to disk when the log streams, or once it is over its memory budget.

        A write that fails (a full disk) raises OSError; the rows written before
        stay, the others are dropped, and the log takes no more.
        """
        pieces: list = []
        for piece in self._pieces:
            if isinstance(piece, list):
                if piece:
                    array = _rows_array(piece, members)
                    ticks = array[..., 0] if members is None else array[0, :, 0]
                    pieces.append((np.ascontiguousarray(ticks), array[..., 1:]))
            else:
                pieces.append(piece)
        if self._consume is not None:
            self._hand_on(pieces)
            return
        in_memory = sum(rows.nbytes for _, rows in pieces)
        if self._stream is None and pieces and in_memory > self._budget:
            self._stream = RowStream.temporary(_row_shape(pieces[0][1]))
        if self._stream is not None:
            if self._broken is not None:
                pieces = []
            try:
                for ticks, rows in pieces:
                    self._write(ticks, rows)
            except OSError as exc:
                self._broken = exc
                self._rows = []
                self._pieces = [self._rows]
                self.append = self._rows.append
                raise
            pieces = []
        self._rows = []
        self._pieces = [*pieces, self._rows]
        self.append = self._rows.append

    def _hand_on(self, pieces: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Pass ``pieces`` to the consumer, forgetting each before the next (if the consumer
        raises, the pieces not handed on yet stay)."""
        while pieces:
            ticks, rows = pieces[0]
            self._rows = []
            self._pieces = [*pieces[1:], self._rows]
            self.append = self._rows.append
            pieces = pieces[1:]
            self._consumed += len(ticks)
            self._consume(ticks * self._step, rows)

    def _write(self, ticks: np.ndarray, rows: np.ndarray) -> None:
        """Hand a block to the stream, less the rows it holds already (a compaction broken
        off after writing a block and before forgetting it leaves the block in memory too)."""
        stream = self._stream
        keep = int(np.searchsorted(ticks, stream.last_tick, side="right"))
        if keep < len(ticks):
            ticks = ticks[keep:]
            stream.append(ticks * self._step, rows[..., keep:, :], last_tick=ticks[-1])

    def drop_tick(self, k: int) -> None:
        """Remove the rows of tick ``k`` at the end (before that tick is run again).

        Only rows since the last compaction are dropped: a tick is never split by one.
        """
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
        in_memory = sum(len(p) if isinstance(p, list) else len(p[0]) for p in self._pieces)
        return in_memory + self._consumed + (self._stream.rows if self._stream is not None else 0)

    def __bool__(self) -> bool:
        return len(self) > 0

    def finish(self, members: int | None) -> None:
        """For a log on disk: write the rows still in memory, then each file's row count into
        its header, and flush them, so that the files are whole (nothing is mapped). A log
        that hands its rows on hands the rest on."""
        if self._consume is not None:
            self.compact(members)
        if self._stream is not None:
            try:
                if self._broken is None:
                    self.compact(members)
            finally:  # what is on disk is whole, even if the rest cannot be written
                self._stream.finish()

    def columns(self, members: int | None, n_components: int) -> tuple[np.ndarray, np.ndarray]:
        """The times (T,) in s and the components, (T, n) or (N, T, n).

        Rows on disk are finished (:meth:`finish`) and come back as memory maps;
        rows in memory are copied only to join pieces. A log that hands its rows on
        has none (the rest are handed on first).
        """
        if self._consume is not None:
            self.finish(members)
        if self._stream is not None:
            self.finish(members)
            return self._stream.arrays()
        pieces = [p for p in self._pieces if not isinstance(p, list) or p]
        if len(pieces) == 1 and not isinstance(pieces[0], list):
            ticks, rows = pieces[0]
            return ticks * self._step, rows
        data = self._to_array(members, n_components)
        ticks = data[..., 0] if members is None else data[0, :, 0]
        return ticks * self._step, data[..., 1:]

    def _to_array(self, members: int | None, n_components: int) -> np.ndarray:
        """All rows in memory as (T, 1 + n) for a single run, or (N, T, 1 + n) for members."""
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


def _row_shape(rows: np.ndarray) -> tuple[int, ...]:
    """The shape of one tick's row of a block: (n,), or (N, n) for members."""
    return rows.shape[1:] if rows.ndim == 2 else (rows.shape[0], rows.shape[2])


def _rows_array(rows: list[tuple], members: int | None) -> np.ndarray:
    if members is None:
        return np.asarray(rows, dtype=float)
    out = np.empty((members, len(rows), len(rows[0])))
    for j, row in enumerate(rows):
        for i, comp in enumerate(row):
            out[:, j, i] = comp
    return out
