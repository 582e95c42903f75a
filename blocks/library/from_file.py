"""From File: a signal y(t) read from a CSV or .npz table of samples, interpolated in time."""

from __future__ import annotations

import functools
import math
import os
import stat
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.results_reading import ReadLimits, ResultsFileError, read_npz
from blocks.engine.untrusted_files import UntrustedFileError, read_file
from blocks.errors import ParameterError
from blocks.library.lookup_table import MAX_BREAKPOINTS
from blocks.library.registry import register
from blocks.library.sorted_table import SortedTable

INTERPOLATIONS = ("linear", "hold")
EXTRAPOLATIONS = ("hold", "error", "zero")
#: The time column or array taken when ``time`` is not given.
DEFAULT_TIME = "t"

# -- what reading a table may cost: checked before any of its numbers is parsed ----------------
# (the file's size from the file system, a CSV's columns from its first row and its rows from
# its lines, an .npz's arrays from the zip's end record and their sizes from its headers). These
# caps are about reading; the samples a table may hold (MAX_BREAKPOINTS) are about the compiled
# tick, and are checked after them.

#: Bytes of a table file (a CSV of MAX_VALUES numbers takes about 200 MB).
MAX_FILE_BYTES = 256 << 20
#: Signal components of a table: columns besides the time (an .npz matrix counts its columns).
MAX_COLUMNS = 1_000
#: Numbers in a table, the times included (rows × columns): 80 MB as float64, so that a
#: recording of 10⁶ samples of several signals plays back.
MAX_VALUES = 10_000_000
#: Arrays in an .npz (one per column at most, and the time).
MAX_ARRAYS = MAX_COLUMNS + 1
#: Bytes a float64 takes: an .npz's arrays may inflate to MAX_VALUES of them.
_FLOAT_BYTES = 8


@register("from_file")
class FromFile(Block):
    """A signal played back from a file of samples: y(t) interpolated between them.

    The file is a table of samples (t_i, y_i), i = 0 .. n−1, read once when the block is
    built (numpy only):

    * ``.csv``: comma-separated numbers, lines starting with ``#`` ignored. A first row
      of names is a header: the time is the column named ``time`` (by default the column
      ``t``, or the first column when none is called ``t``) and the others are signals,
      taken by name. Without a header the first column is the time and every other
      column a signal, in order.
    * ``.npz`` (``numpy.savez``): the time is the array ``time`` (default ``t``), the
      signals the other arrays, each of n values (one component) or n rows of k (k
      components), in the order they were saved.

    With ``linear`` interpolation y(t) = y_i + (y_{i+1} − y_i)/(t_{i+1} − t_i)·(t − t_i) for
    t_i ≤ t ≤ t_{i+1}, as ``numpy.interp`` (each column is a ``lookup_table`` of the time,
    so y = y_i exactly at t = t_i); with ``hold``, y(t) = y_i (a zero-order hold: the
    last sample at or before t). Outside [t_0, t_{n−1}], ``extrapolation`` holds the end
    samples (``hold``), gives 0 (``zero``), or stops the run with an error naming the
    block, t and the file's time range (``error``). Held, the samples' times are time
    events for continuous blocks it feeds: the solver ends a step exactly at each.

    The samples are the block's constants: constant arrays passed to the compiled code,
    and each tick one binary search for t (``ops.search``; a file of at most 16 samples is
    a chain of comparisons), so the block traces, compiles and exports as an FMU (with the
    table inside) whatever the file's length, and a file may hold 2 to 10,000,000 samples
    (a run keeps about 3 copies of them, 8 bytes a number: a file of 10⁶ rows of one
    signal adds about 50 MB).

    A table file may come from anyone, so what reading it costs is capped before any
    number is parsed: at most 256 MiB, 1,000 signal columns and 10,000,000 numbers (an
    ``.npz`` is refused from its zip headers, before anything is inflated; nothing in it is
    unpickled), and only a regular file is read (not a FIFO or a device). In a diagram file
    the path is relative to the diagram file's folder and must stay inside it: an absolute
    path, a ``..`` that climbs out or a symlink that points out is refused at its line.

    Parameters
    ----------
    file
        Path of the ``.csv`` or ``.npz`` file; in a diagram file, relative to the diagram
        file's folder and inside it (symlinks resolved).
    columns
        The signal columns (CSV header names, or .npz array names) that make y, in order;
        default every column but the time. A CSV without a header has none to name.
    interpolation
        ``linear`` (default) or ``hold`` (zero-order: the last sample at or before t).
    extrapolation
        Outside the file's time range: ``hold`` the first/last sample (default), ``zero``,
        or ``error`` (the run stops).
    time
        The name of the time column or array (its values in s, strictly increasing);
        default ``t`` (in a CSV, the first column when none is called ``t``).

    Example: a file ``drive.csv`` of lines ``t,torque``, ``0,0``, ``1,2``, ``3,2`` gives,
    with ``FromFile("drive.csv")``, y = 1 at t = 0.5 s, 2 from 1 s to 3 s and after (held);
    with ``interpolation="hold"`` y = 0 at t = 0.5 s.
    """

    #: A diagram file may name only a table inside its own folder.
    folder_files = frozenset({"file"})

    def __init__(
        self,
        file: str | os.PathLike,
        columns: Sequence[str] | None = None,
        interpolation: str = "linear",
        extrapolation: str = "hold",
        time: str | None = None,
    ) -> None:
        self.file = file
        self.columns = columns
        self.interpolation = interpolation
        self.extrapolation = extrapolation
        self.time = time
        name = "from_file"
        if not isinstance(file, (str, os.PathLike)) or not str(file):
            raise ParameterError(
                f"{name}: file must be the path of a .csv or .npz file, got {file!r}"
            )
        if interpolation not in INTERPOLATIONS:
            raise ParameterError(
                f"{name}: interpolation must be linear or hold, got {interpolation!r}"
            )
        if extrapolation not in EXTRAPOLATIONS:
            raise ParameterError(
                f"{name}: extrapolation must be hold, error or zero, got {extrapolation!r}"
            )
        if columns is not None and (
            isinstance(columns, str) or not all(isinstance(c, str) for c in columns)
        ):
            raise ParameterError(f"{name}: columns must be a list of names, got {columns!r}")
        if time is not None and not isinstance(time, str):
            raise ParameterError(f"{name}: time must be a column name, got {time!r}")
        path = Path(file)
        label = path.name
        try:
            times, values, names = read_table(path, columns, time)
            _check_table(label, times, values, names)
        except ParameterError as exc:
            exc.parameter = exc.parameter or "file"  # the table it read is the file's
            raise
        #: The samples: times t_i (s), shape (n,), and values, shape (n, width).
        self.times, self.values = times, values
        #: The name of each component of y (a column, or ``array[k]`` of an .npz matrix).
        self.names = names
        self._t0, self._t1 = float(times[0]), float(times[-1])
        self._label = label
        if extrapolation == "error":
            self.fault_description = (
                f"t is outside the time range [{self._t0!r}, {self._t1!r}] s of {label}"
            )
        super().__init__(outputs={"y": values.shape[1]}, feedthrough=False)

    def output(self, t, state, inputs):
        outside = None if self.extrapolation == "hold" else (t < self._t0) | (t > self._t1)
        if self.extrapolation == "error" and ops.any_true(outside):
            raise ValueError(
                f"from_file: t = {t!r} s is outside the time range [{self._t0!r}, "
                f"{self._t1!r}] s of {self._label} (extrapolation: error)"
            )
        table, columns = self._table, range(self.values.shape[1])
        if self.interpolation == "linear":
            x = ops.clip(t, self._t0, self._t1)
            i = None if table.chained(x) else table.segment(x)  # one search for every column
            y = [table.linear(x, j, i) for j in columns]
        else:  # the sample at the last t_i ≤ t (the first one before t_0)
            i = None if table.chained(t) else table.segment(t)
            y = [table.hold(t, j, i) for j in columns]
        if self.extrapolation == "zero":
            y = [ops.where(outside, 0.0, v) for v in y]
        return (tuple(y),)

    @property
    def has_time_events(self) -> bool:
        """Held between its samples, the table switches at its sample times (time events)."""
        return self.interpolation == "hold"

    def next_time_event(self, t: float) -> float:
        """The first sample time after ``t`` (s) at which the held value changes.

        With ``zero`` extrapolation also t_0 (from 0 to y_0) and the float just after
        the last sample (from it to 0).
        """
        switches = self._switches
        i = int(np.searchsorted(switches, t, side="right"))
        return float(switches[i]) if i < switches.size else math.inf

    @functools.cached_property
    def _switches(self) -> np.ndarray:
        """The times (s) at which the held output changes, increasing."""
        if self.extrapolation == "zero":
            after = np.nextafter(self.times[-1], np.inf)
            return np.concatenate([self.times, [after]])
        return self.times[1:]

    @functools.cached_property
    def _table(self) -> SortedTable:
        """The samples as one sorted table of the time, built when the block first runs.

        Not when it is built: checking a diagram costs the reading of its table alone.
        """
        return SortedTable(self.times, [self.values[:, j] for j in range(self.values.shape[1])])


def read_table(
    path: Path, columns: Sequence[str] | None, time: str | None
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The times (n,), the values (n, width) and the component names of a .csv or .npz file.

    ParameterError, naming the file, when it cannot be read or lacks a column asked for.
    """
    suffix = path.suffix.casefold()
    if suffix not in (".csv", ".npz"):
        raise ParameterError(
            f"from_file: {path.name} is not a .csv or .npz file (the file's type is taken "
            "from its extension)"
        )
    try:
        _check_file(path)
        if suffix == ".npz":
            return _read_npz(path, columns, time)
        return _read_csv(path, columns, time)
    except UntrustedFileError as exc:  # swapped for a link, a FIFO or a bigger file meanwhile
        raise ParameterError(f"from_file: {exc}") from None
    except OSError as exc:
        raise ParameterError(f"from_file: cannot read {path.name}: {exc.strerror or exc}") from None


def _check_file(path: Path) -> None:
    """A regular file of at most MAX_FILE_BYTES; ParameterError otherwise (before reading it)."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ParameterError(f"from_file: no such file {str(path)!r}") from None
    if not stat.S_ISREG(info.st_mode):
        raise ParameterError(
            f"from_file: {str(path)!r} is not a regular file (a folder, a FIFO or a device)"
        )
    if info.st_size > MAX_FILE_BYTES:
        raise ParameterError(
            f"from_file: {path.name} is {info.st_size} bytes, more than the cap of "
            f"{MAX_FILE_BYTES} bytes of a table file"
        )


def _check_samples(label: str, n: int) -> None:
    """2 to MAX_BREAKPOINTS samples (the length of a table the compiled tick searches)."""
    if not 2 <= n <= MAX_BREAKPOINTS:
        raise ParameterError(
            f"from_file: {label} has {n:,} samples; a file may have 2 to {MAX_BREAKPOINTS:,}"
            + (": resample it onto fewer times" if n > MAX_BREAKPOINTS else "")
        )


def _check_columns(label: str, columns: int) -> None:
    if columns > MAX_COLUMNS:
        raise ParameterError(
            f"from_file: {label} has {columns} signal columns, more than the cap of {MAX_COLUMNS}"
        )


def _read_csv(
    path: Path, columns: Sequence[str] | None, time: str | None
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    label = path.name
    try:
        text = read_file(path, MAX_FILE_BYTES, follow_symlinks=True)  # regular files only
        lines = text.decode("utf-8-sig").splitlines()
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"from_file: {label} is not UTF-8 text (byte {exc.start}): a CSV table is text"
        ) from None
    first = next((k for k, line in enumerate(lines) if line.strip() and not _comment(line)), None)
    if first is None:
        raise ParameterError(f"from_file: {label} has no rows of samples")
    _check_columns(label, lines[first].count(","))  # before the row is split into fields
    fields = [f.strip().strip('"').strip() for f in lines[first].split(",")]
    header = not all(_is_number(f) for f in fields)
    body = [line for line in lines[first + 1 if header else first :] if line.strip()]
    rows = sum(1 for line in body if not _comment(line))
    if not rows:
        raise ParameterError(f"from_file: {label} has no rows of samples")
    if rows * len(fields) > MAX_VALUES:
        raise ParameterError(
            f"from_file: {label} has {rows} rows of {len(fields)} numbers "
            f"({rows * len(fields)}), more than the cap of {MAX_VALUES} numbers in a table"
        )
    _check_samples(label, rows)
    try:
        data = np.loadtxt(
            body,
            delimiter=",",
            comments="#",
            ndmin=2,
            dtype=float,
        )
    except ValueError as exc:
        raise ParameterError(f"from_file: {label}: {exc}") from None
    if data.shape[1] != len(fields):
        raise ParameterError(
            f"from_file: {label}: the rows have {data.shape[1]} columns, the first row "
            f"{len(fields)}"
        )
    if not header:
        if columns is not None or time is not None:
            raise ParameterError(
                f"from_file: {label} has no header row, so its columns have no names: leave "
                "out columns and time (the first column is the time)"
            )
        names = [f"column {k + 1}" for k in range(1, len(fields))]
        return data[:, 0], data[:, 1:], names
    if len(set(fields)) != len(fields):
        twice = sorted({f for f in fields if fields.count(f) > 1})
        raise ParameterError(f"from_file: {label}: the header names {twice[0]!r} twice")
    if time is not None:
        if time not in fields:
            raise ParameterError(_missing(label, "column", time, fields), parameter="time")
        k_time = fields.index(time)
    else:
        k_time = fields.index(DEFAULT_TIME) if DEFAULT_TIME in fields else 0
    wanted = [f for k, f in enumerate(fields) if k != k_time] if columns is None else columns
    for c in wanted:
        if c not in fields:
            raise ParameterError(_missing(label, "column", c, fields), parameter="columns")
        if c == fields[k_time]:
            raise ParameterError(
                f"from_file: {label}: column {c!r} is the time, not a signal", parameter="columns"
            )
    if not wanted:
        raise ParameterError(f"from_file: {label} has no signal column besides the time")
    values = np.stack([data[:, fields.index(c)] for c in wanted], axis=1)
    return data[:, k_time], values, list(wanted)


def _read_npz(
    path: Path, columns: Sequence[str] | None, time: str | None
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    label = path.name
    time = DEFAULT_TIME if time is None else time
    inflated = MAX_VALUES * _FLOAT_BYTES
    limits = ReadLimits(max_arrays=MAX_ARRAYS, max_array_bytes=inflated, max_total_bytes=inflated)
    try:  # its zip directory counted, each array's size and header checked before inflating
        stored_arrays = read_npz(path.resolve(), limits)  # a link within the folder, as a CSV
    except ResultsFileError as exc:
        reason = str(exc)
        if not reason.startswith(f"{path}: "):  # the zip itself is damaged
            reason = f"{label} is not an .npz archive (a damaged zip, or an array cut short)"
        raise ParameterError(f"from_file: {reason}") from None
    numbers = sum(a.size for a in stored_arrays.values())
    if numbers > MAX_VALUES:
        raise ParameterError(
            f"from_file: {label} holds {numbers} numbers, more than the cap of {MAX_VALUES}"
        )
    stored = list(stored_arrays)
    if time not in stored:
        raise ParameterError(_missing(label, "array", time, stored), parameter="time")
    wanted = [a for a in stored if a != time] if columns is None else list(columns)
    if not wanted:
        raise ParameterError(f"from_file: {label} has no signal array besides {time!r}")
    arrays = {}
    for a in (time, *wanted):
        if a not in stored:
            raise ParameterError(_missing(label, "array", a, stored), parameter="columns")
        arrays[a] = np.asarray(stored_arrays[a], dtype=float)
    times = arrays[time]
    if times.ndim != 1:
        raise ParameterError(
            f"from_file: {label}: the time {time!r} must be one value per sample, got shape "
            f"{times.shape}"
        )
    parts, names = [], []
    for a in wanted:
        if a == time:
            raise ParameterError(
                f"from_file: {label}: array {a!r} is the time, not a signal", parameter="columns"
            )
        x = arrays[a]
        if x.ndim not in (1, 2) or x.shape[0] != times.size:
            raise ParameterError(
                f"from_file: {label}: array {a!r} must have one value or one row per sample "
                f"({times.size}), got shape {x.shape}"
            )
        x = x.reshape(times.size, -1)
        _check_columns(label, sum(p.shape[1] for p in parts) + x.shape[1])
        parts.append(x)
        names += [a] if arrays[a].ndim == 1 else [f"{a}[{k}]" for k in range(x.shape[1])]
    return times, np.concatenate(parts, axis=1), names


def _check_table(label: str, times: np.ndarray, values: np.ndarray, names: list[str]) -> None:
    """2 to MAX_BREAKPOINTS samples, finite, at strictly increasing times; ParameterError
    naming the file."""
    _check_samples(label, times.size)
    if values.shape[1] == 0:
        raise ParameterError(f"from_file: {label} has no signal columns")
    bad = np.flatnonzero(~np.isfinite(times))
    if bad.size:
        raise ParameterError(
            f"from_file: {label}: the time of sample {bad[0]} is {float(times[bad[0]])!r}, "
            "not finite"
        )
    back = np.flatnonzero(np.diff(times) <= 0.0)
    if back.size:
        i = int(back[0]) + 1
        raise ParameterError(
            f"from_file: {label}: the times must be strictly increasing, but sample {i} "
            f"(t = {float(times[i])!r} s) follows t = {float(times[i - 1])!r} s"
        )
    rows, cols = np.nonzero(~np.isfinite(values))
    if rows.size:
        i, j = int(rows[0]), int(cols[0])
        raise ParameterError(
            f"from_file: {label}: {names[j]!r} is {float(values[i, j])!r} at t = "
            f"{float(times[i])!r} s "
            f"(sample {i}): the values must be finite"
        )


def _missing(label: str, kind: str, name: str, present: Sequence[str]) -> str:
    return f"from_file: {label} has no {kind} {name!r} (its {kind}s: {', '.join(present)})"


def _comment(line: str) -> bool:
    return line.lstrip().startswith("#")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


__all__ = ["FromFile", "read_table"]
