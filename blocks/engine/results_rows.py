"""The rows layout of a results folder: per recorder, .npy files that grow as the run goes.

A run's rows go to disk while it runs, so that stopping it costs a header fix-up
and not a rewrite of everything it computed. Recorder ``I`` of a run has two
files, written in its staging folder chunk by chunk:

- ``time-I.npy``: its sample times, float64 (T,), in s;
- ``rows-I.npy``: its recorded components, float64 (T, n), or (T, N, n) for N
  members (tick-major, so that the file grows by appending; read back as (N, T, n)).

Both are ordinary ``.npy`` files (``numpy.load(path, mmap_mode="r")`` opens them).
Their header is padded to :data:`HEADER_BYTES` so that the final row count is
written in place; until :meth:`RowStream.finish` it says zero rows. Which signals
a rows file holds, and their widths, is the ``row_files`` entry of metadata.json:
one list per recorder of ``[name, width]``, in column order.

Reading (:func:`read_row_files`) trusts nothing: only regular files are opened,
never through a symlink; the header must describe float64 rows whose size is the
file's size; the arrays are memory-mapped (copy on write), so a run of any
length loads without being read into memory.
"""

from __future__ import annotations

import math
import os
import struct
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from blocks.engine.results_reading import ROWS_KEY, ReadLimits, ResultsFileError, json_kind
from blocks.engine.results_writing import same_times

#: Bytes of every header this module writes (magic, version, length, padded dict), 64-aligned.
HEADER_BYTES = 128

#: Bytes a file of the staging folder may hold unsynced before it is flushed to the disk, so that
#: the final flush of a save is bounded whatever the run's length.
SYNC_BYTES = 64 * 2**20

#: The metadata.json entry that lists the signals of each rows file.
MANIFEST_KEY = ROWS_KEY

_MAGIC = b"\x93NUMPY\x01\x00"
_FLOAT64 = np.dtype("<f8")


@dataclass(frozen=True)
class StoredRows:
    """Rows a run streamed into a folder as it went: the folder and their ``row_files`` entry."""

    folder: Path
    manifest: list[list[list[str | int]]]


def row_file_names(index: int) -> tuple[str, str]:
    """The time file and rows file of recorder ``index``: ``time-I.npy``, ``rows-I.npy``."""
    return f"time-{index}.npy", f"rows-{index}.npy"


def npy_header(shape: tuple[int, ...]) -> bytes:
    """The .npy (version 1.0) header of a C-ordered float64 array of ``shape``, padded to
    :data:`HEADER_BYTES` so that any row count fits in the same bytes."""
    text = f"{{'descr': '<f8', 'fortran_order': False, 'shape': {tuple(shape)!r}, }}"
    room = HEADER_BYTES - len(_MAGIC) - 2
    if len(text) + 1 > room:
        raise ValueError(f"an array of shape {shape} needs a longer .npy header")
    return _MAGIC + struct.pack("<H", room) + (text.ljust(room - 1) + "\n").encode("latin1")


class RowFile:
    """One growing .npy file of float64 rows of ``row_shape``, written at explicit offsets.

    Writes go to the offset of a row index (``os.pwrite``), so a write broken off
    (Ctrl-C, a full disk) leaves nothing that counts: the next write overwrites
    it, and :meth:`finish` cuts the file to the rows that count.
    """

    def __init__(self, file: BinaryIO, row_shape: tuple[int, ...], *, durable: bool) -> None:
        self.file = file
        self.row_shape = tuple(int(n) for n in row_shape)
        self.row_bytes = 8 * math.prod(self.row_shape)
        self.durable = durable
        #: Bytes written since the last flush to the disk.
        self.unsynced = 0
        self._write(0, npy_header((0, *self.row_shape)))

    def write_rows(self, start: int, rows: np.ndarray) -> None:
        """Write ``rows`` (tick-major, C order) as rows ``start, start + 1, ...``."""
        data = np.ascontiguousarray(rows, dtype=_FLOAT64)
        self._write(HEADER_BYTES + start * self.row_bytes, memoryview(data).cast("B"))
        if self.durable and self.unsynced >= SYNC_BYTES:
            os.fdatasync(self.file.fileno())
            self.unsynced = 0

    def finish(self, rows: int) -> None:
        """Cut the file to ``rows`` rows, write their count into the header, flush to the disk."""
        fd = self.file.fileno()
        os.ftruncate(fd, HEADER_BYTES + rows * self.row_bytes)
        self._write(0, npy_header((rows, *self.row_shape)))
        if self.durable:
            os.fsync(fd)
            self.unsynced = 0

    def mapped(self, rows: int) -> np.ndarray:
        """The first ``rows`` rows, memory-mapped copy-on-write (an empty array for none)."""
        shape = (rows, *self.row_shape)
        if rows == 0 or self.row_bytes == 0:
            return np.zeros(shape)
        return np.memmap(self.file, dtype=_FLOAT64, mode="c", offset=HEADER_BYTES, shape=shape)

    def _write(self, offset: int, data: bytes | memoryview) -> None:
        view = memoryview(data).cast("B")
        fd = self.file.fileno()
        while view:
            n = os.pwrite(fd, view, offset)
            view, offset = view[n:], offset + n
            self.unsynced += n


class RowStream:
    """One recorder's rows on disk: its time file and rows file, and the rows that count.

    ``committed`` is ``(rows, last tick)``, set in one assignment once both files
    hold a block of rows, so that a block is in the files or it is not, whatever
    interrupts the writing (a signal raises between any two Python steps).
    """

    def __init__(self, time_file: RowFile, rows_file: RowFile) -> None:
        self.time_file = time_file
        self.rows_file = rows_file
        self.committed: tuple[int, float] = (0, -math.inf)
        self.members = len(rows_file.row_shape) == 2

    @classmethod
    def create(cls, folder: Path, index: int, row_shape: tuple[int, ...]) -> RowStream:
        """Recorder ``index``'s files in ``folder`` (a staging folder), flushed as they grow."""
        time_name, rows_name = row_file_names(index)
        return cls(
            RowFile(_new_file(folder / time_name), (), durable=True),
            RowFile(_new_file(folder / rows_name), row_shape, durable=True),
        )

    @classmethod
    def temporary(cls, row_shape: tuple[int, ...]) -> RowStream:
        """Anonymous files (gone when closed), for rows kept off the memory of a long run."""
        return cls(
            RowFile(_temporary_file(), (), durable=False),
            RowFile(_temporary_file(), row_shape, durable=False),
        )

    @property
    def rows(self) -> int:
        """The rows both files hold."""
        return self.committed[0]

    @property
    def last_tick(self) -> float:
        """The tick of the last row the files hold (-inf before the first)."""
        return self.committed[1]

    @property
    def unsynced(self) -> int:
        """Bytes written to the files and not yet flushed to the disk."""
        return self.time_file.unsynced + self.rows_file.unsynced

    def append(self, seconds: np.ndarray, rows: np.ndarray, last_tick: float) -> None:
        """Rows at times ``seconds``, the last at tick ``last_tick``: (T, n), or (N, T, n)."""
        if not len(seconds):
            return
        count = self.rows
        tick_major = rows.transpose(1, 0, 2) if self.members else rows
        self.time_file.write_rows(count, seconds)
        self.rows_file.write_rows(count, tick_major)
        self.committed = (count + len(seconds), float(last_tick))

    def finish(self) -> None:
        """Write the row counts into both headers and flush both files to the disk."""
        for file in (self.time_file, self.rows_file):
            file.finish(self.rows)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The times (T,) and the rows, (T, n) or (N, T, n), memory-mapped."""
        rows = self.rows_file.mapped(self.rows)
        return self.time_file.mapped(self.rows), rows.transpose(1, 0, 2) if self.members else rows


#: Bytes of rows copied at a time when arrays in memory are written as rows files.
WRITE_CHUNK_BYTES = 16 * 2**20


def write_row_files(
    folder: Path,
    t: np.ndarray,
    signals: dict[str, np.ndarray],
    times: dict[str, np.ndarray],
    members: int | None,
) -> list[list[list[str | int]]]:
    """Write ``signals`` into ``folder`` as rows files, one per time base (``t``'s first).

    Returns the ``row_files`` entry of metadata.json: per file, ``[name, width]``
    of its signals in column order.
    """
    groups: list[tuple[np.ndarray, list[str]]] = [(t, [])]
    for name in signals:
        for base, names in groups:
            if same_times(times[name], base):
                names.append(name)
                break
        else:
            groups.append((times[name], [name]))
    manifest = []
    for index, (base, names) in enumerate(groups):
        widths = [signals[name].shape[-1] for name in names]
        shape = (sum(widths),) if members is None else (members, sum(widths))
        stream = RowStream.create(folder, index, shape)
        step = max(1, WRITE_CHUNK_BYTES // (8 * max(1, math.prod(shape))))
        for lo in range(0, len(base), step):
            hi = min(len(base), lo + step)
            parts = [signals[name][..., lo:hi, :] for name in names]
            empty = (hi - lo, 0) if members is None else (members, hi - lo, 0)
            rows = np.concatenate(parts, axis=-1) if parts else np.zeros(empty)
            stream.append(base[lo:hi], rows, last_tick=hi - 1)
        stream.finish()
        manifest.append([[name, width] for name, width in zip(names, widths, strict=True)])
    return manifest


def _new_file(path: Path) -> BinaryIO:
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
    return open(fd, "r+b", buffering=0)  # open as long as the stream


def _temporary_file() -> BinaryIO:
    return tempfile.TemporaryFile(prefix="blocks-record-", buffering=0)


# -- reading ------------------------------------------------------------------------------------


def read_row_files(
    folder: Path,
    meta: dict[str, Any],
    limits: ReadLimits,
    open_file: Callable[[str], BinaryIO],
) -> dict[str, np.ndarray]:
    """The arrays of a folder in the rows layout, named as in a results.npz.

    ``t`` is recorder 0's time; each signal is a memory-mapped view of its rows
    file; a signal of another recorder comes with its time as ``t@NAME``.
    ``meta`` is the checked metadata.json, whose ``row_files`` says what each
    rows file holds; anything that does not fit raises :class:`ResultsFileError`.
    ``open_file(name)`` opens a file of the folder for reading, as a regular file
    of the folder only (:meth:`blocks.engine.untrusted_files.UntrustedFolder.open`).
    """
    opened = open_file
    groups = _manifest(folder / "metadata.json", meta, limits)
    members = meta.get("members")
    arrays: dict[str, np.ndarray] = {}
    for index, group in enumerate(groups):
        time_name, rows_name = row_file_names(index)
        t = map_rows_file(opened(time_name), folder / time_name, 1)
        width = sum(w for _name, w in group)
        rows = map_rows_file(opened(rows_name), folder / rows_name, 2 if members is None else 3)
        want = (len(t), width) if members is None else (len(t), members, width)
        if rows.shape != want:
            raise ResultsFileError(
                f"{folder / rows_name}: has shape {rows.shape}; {time_name} and "
                f"{folder / 'metadata.json'} say {want}"
            )
        values = rows if members is None else rows.transpose(1, 0, 2)
        if index == 0:
            arrays["t"] = t
        lo = 0
        for name, w in group:
            arrays[name] = values[..., lo : lo + w]
            if index:
                arrays[f"t@{name}"] = t
            lo += w
    return arrays


def _manifest(path: Path, meta: dict[str, Any], limits: ReadLimits) -> list[list[tuple[str, int]]]:
    """The ``row_files`` entry of metadata.json, checked: per recorder, ``[name, width]`` pairs."""
    groups = meta.get(MANIFEST_KEY)
    if not isinstance(groups, list) or not groups:
        raise ResultsFileError(
            f"{path}: {MANIFEST_KEY}: expected a list of the signals of each rows file, "
            f"got {json_kind(groups)}"
        )
    if 2 * len(groups) > limits.max_arrays:
        raise ResultsFileError(
            f"{path}: {MANIFEST_KEY}: names {2 * len(groups)} files, more than the cap of "
            f"{limits.describe('arrays')}"
        )
    checked: list[list[tuple[str, int]]] = []
    seen: set[str] = set()
    for i, group in enumerate(groups):
        if not isinstance(group, list):
            raise ResultsFileError(
                f"{path}: {MANIFEST_KEY}[{i}]: expected a list of [name, width], "
                f"got {json_kind(group)}"
            )
        pairs = []
        for j, pair in enumerate(group):
            where = f"{path}: {MANIFEST_KEY}[{i}][{j}]"
            ok = isinstance(pair, list) and len(pair) == 2
            name, width = pair if ok else (None, None)
            if not (isinstance(name, str) and type(width) is int and width > 0):
                raise ResultsFileError(f"{where}: expected [name, width], got {json_kind(pair)}")
            if name == "t" or name.startswith("t@") or name in seen:
                raise ResultsFileError(f"{where}: the signal name {name!r} is taken")
            seen.add(name)
            pairs.append((name, width))
        checked.append(pairs)
    return checked


def map_rows_file(file: BinaryIO, path: Path, ndim: int) -> np.ndarray:
    """The .npy file ``file`` (named ``path``) of float64 numbers in ``ndim`` dimensions,
    memory-mapped copy-on-write, after its header is checked (C order, a shape whose size
    is the file's); ``file`` is closed (the map keeps its own handle)."""
    from numpy.lib import format as npy

    with file as f:
        try:
            if npy.read_magic(f) != (1, 0):
                raise ValueError("not version 1.0")
            shape, fortran, dtype = npy.read_array_header_1_0(f)
        except (ValueError, OSError, SyntaxError, EOFError):
            raise ResultsFileError(f"{path}: is not a .npy file of `blocks run`") from None
        if dtype != _FLOAT64 or fortran:
            raise ResultsFileError(f"{path}: holds {dtype}, not float64 numbers in C order")
        if len(shape) != ndim:
            raise ResultsFileError(f"{path}: has {len(shape)} dimensions, not {ndim}")
        offset = f.tell()
        if offset + 8 * math.prod(shape) != os.fstat(f.fileno()).st_size:
            raise ResultsFileError(f"{path}: declares shape {shape}, which does not match its size")
        if math.prod(shape) == 0:
            return np.zeros(shape)
        return np.memmap(f, dtype=_FLOAT64, mode="c", offset=offset, shape=shape)
