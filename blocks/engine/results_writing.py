"""Writing a run's files: each one written whole and flushed to the disk before it counts.

A save writes into a staging folder that nobody reads yet (:func:`write_new`,
:func:`write_npz`); a file that stands alone, such as an SVG or a saved
diagram, is written beside its target and renamed over it (:func:`write_atomic`),
so a reader sees the old file or the new one, never half of one. The CSV is
written here too (:func:`write_csv`), a chunk of rows at a time: its numbers
round-trip exactly.
"""

from __future__ import annotations

import csv
import io
import os
import tempfile
from pathlib import Path

import numpy as np


def write_atomic(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp makes 0600; results are ordinary files
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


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
    stream: io.TextIOBase,
    t: np.ndarray,
    signals: dict[str, np.ndarray],
    times: dict[str, np.ndarray],
    members: int | None,
) -> None:
    """The signals on the time base ``t`` as CSV: ``t``, then ``block.port[i]`` columns.

    Member runs name columns ``block.port[member][i]``. Signals on another time
    base are left out: a CSV has one time column. Each number is its ``repr``,
    which round-trips exactly. Rows are formatted :data:`CSV_CHUNK_ROWS` at a time.
    """
    columns = [("t", t)]
    for name, values in signals.items():
        if not same_times(times[name], t):
            continue
        if members is None:
            columns += [(f"{name}[{i}]", values[:, i]) for i in range(values.shape[1])]
        else:
            for m in range(values.shape[0]):
                columns += [(f"{name}[{m}][{i}]", values[m, :, i]) for i in range(values.shape[2])]
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow([c[0] for c in columns])
    for lo in range(0, len(t), CSV_CHUNK_ROWS):
        data = np.column_stack([c[1][lo : lo + CSV_CHUNK_ROWS] for c in columns])
        rows = data.astype(float).tolist()  # Python floats: repr round-trips each exactly
        stream.writelines(",".join(map(repr, row)) + "\n" for row in rows)


def same_times(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two time bases are the same samples (then a signal shares the main ``t``)."""
    return a.shape == b.shape and bool(np.array_equal(a, b))


def current_umask() -> int:
    """The process's umask (reading it means setting it: it is set straight back)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask
