"""Writing a run's files: each one written whole and flushed to the disk before it counts.

A save writes into a staging folder that nobody reads yet (:func:`write_new`,
:func:`write_npz`); a file that stands alone, such as an SVG or a saved
diagram, is written beside its target and renamed over it (:func:`write_atomic`),
so a reader sees the old file or the new one, never half of one. The CSV is
written here too (:func:`write_csv`), a chunk of rows at a time: its numbers
round-trip exactly.

What a save writes at its end is bounded, so that stopping a run of any length
saves within seconds: results.npz only up to :data:`MAX_NPZ_BYTES` of arrays
(a longer run keeps the rows files it streamed, :mod:`blocks.engine.results_rows`),
results.csv only where it cannot exceed :data:`MAX_CSV_BYTES` (:func:`csv_too_big`).
"""

from __future__ import annotations

import csv
import io
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np


def write_atomic(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    with writing_atomically(path, "wb") as f:
        f.write(data)
    return path


@contextmanager
def writing_atomically(path: Path, mode: str = "w") -> Iterator[IO[Any]]:
    """A file to write ``path`` through, as it goes: a temporary file beside it, flushed to the
    disk and renamed over ``path`` on a clean exit, removed on an exception (Ctrl-C too)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp makes 0600; results are ordinary files
        with os.fdopen(fd, mode, **({} if "b" in mode else {"newline": ""})) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_new(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` and flush it to the disk (a file of a staging folder)."""
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    return path


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``arrays`` to ``path`` as an uncompressed npz and flush it to the disk."""
    with open(path, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    return path


#: Rows of the CSV formatted at a time (bounded memory for runs of any length).
CSV_CHUNK_ROWS = 20_000

#: Largest results.csv a save writes (bytes): formatting takes about 0.7 s a million numbers,
#: so a bound keeps a stopped run's save short; `blocks export` writes any CSV on demand.
MAX_CSV_BYTES = 50 * 10**6

#: Most bytes a number takes in the CSV with its comma (``-2.2250738585072014e-308,``).
CSV_NUMBER_BYTES = 25

#: Largest arrays (bytes in all) a save gathers into results.npz; a longer run's rows stay
#: in the rows files they were streamed to.
MAX_NPZ_BYTES = 100 * 10**6


def csv_text(
    t: np.ndarray,
    signals: dict[str, np.ndarray],
    times: dict[str, np.ndarray],
    members: int | None,
) -> str:
    """The signals on the time base ``t`` as CSV text (see :func:`write_csv`)."""
    text = io.StringIO()
    write_csv_rows(text, t, signals, times, members)
    return text.getvalue()


def write_csv(
    path: Path,
    t: np.ndarray,
    signals: dict[str, np.ndarray],
    times: dict[str, np.ndarray],
    members: int | None,
) -> Path:
    """Write the CSV to ``path`` chunk by chunk and flush it to the disk."""
    with open(path, "w", newline="") as f:
        write_csv_rows(f, t, signals, times, members)
        f.flush()
        os.fsync(f.fileno())
    return path


def write_csv_rows(
    stream: IO[str],
    t: np.ndarray,
    signals: dict[str, np.ndarray],
    times: dict[str, np.ndarray],
    members: int | None,
    progress: Callable[[int, int], None] | None = None,
) -> None:
    """The signals on the time base ``t`` as CSV: ``t``, then ``block.port[i]`` columns.

    Member runs name columns ``block.port[member][i]``. Signals on another time
    base are left out: a CSV has one time column. Each number is its ``repr``,
    which round-trips exactly. Rows are formatted :data:`CSV_CHUNK_ROWS` at a time,
    so memory stays bounded whatever the length; ``progress(rows, total)`` is
    called after each chunk.
    """
    columns = csv_columns(t, signals, times, members)
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow([c[0] for c in columns])
    for lo in range(0, len(t), CSV_CHUNK_ROWS):
        data = np.column_stack([c[1][lo : lo + CSV_CHUNK_ROWS] for c in columns])
        rows = data.astype(float).tolist()  # Python floats: repr round-trips each exactly
        stream.writelines(",".join(map(repr, row)) + "\n" for row in rows)
        if progress is not None:
            progress(min(len(t), lo + CSV_CHUNK_ROWS), len(t))


def csv_columns(
    t: np.ndarray,
    signals: dict[str, np.ndarray],
    times: dict[str, np.ndarray],
    members: int | None,
) -> list[tuple[str, np.ndarray]]:
    """The CSV's columns, ``(header, values)``: ``t``, then each component of each signal
    on the time base ``t`` (``block.port[i]``, or ``block.port[member][i]``)."""
    columns = [("t", t)]
    for name, values in signals.items():
        if not same_times(times[name], t):
            continue
        if members is None:
            columns += [(f"{name}[{i}]", values[:, i]) for i in range(values.shape[1])]
        else:
            for m in range(values.shape[0]):
                columns += [(f"{name}[{m}][{i}]", values[m, :, i]) for i in range(values.shape[2])]
    return columns


def csv_too_big(
    t: np.ndarray, signals: dict[str, np.ndarray], times: dict[str, np.ndarray]
) -> str | None:
    """Why a save leaves out results.csv (it could exceed :data:`MAX_CSV_BYTES`), or None.

    Judged on shapes alone, at the most bytes a number can take, so that a long
    run is not read to decide: a signal whose time base has as many samples as
    ``t`` counts as on it.
    """
    columns, header = 1, 2
    for name, values in signals.items():
        if times[name] is t or times[name].shape == t.shape:
            components = math.prod(values.shape) // max(1, len(t))
            columns += components
            header += components * (len(name) + 16)  # the name, [member][i] and a comma
    size = len(t) * columns * CSV_NUMBER_BYTES + header
    if size <= MAX_CSV_BYTES:
        return None
    return (
        f"results.csv not written: {len(t)} rows of {columns} columns could take "
        f"{size / 1e6:.0f} MB, more than the {MAX_CSV_BYTES / 1e6:g} MB a save writes"
    )


def same_times(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two time bases are the same samples (then a signal shares the main ``t``)."""
    return a is b or (a.shape == b.shape and bool(np.array_equal(a, b)))


def current_umask() -> int:
    """The process's umask (reading it means setting it: it is set straight back)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask
