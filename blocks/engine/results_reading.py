"""Reading results that may come from anywhere: caps checked before anything is inflated.

A results folder is ordinary files that anyone can hand over, so nothing in them
is trusted. Each file is opened through :mod:`blocks.engine.untrusted_files`
(a regular file of the folder, no link followed, no device or FIFO read, its
size capped before a byte is read). A results.npz is a zip, where a few
megabytes can declare (and inflate to) gigabytes: its directory and headers are
checked against :class:`ReadLimits` first, each array is read as plain numbers
(nothing is unpickled), and the arrays and metadata.json are checked to have
the shapes a run writes. What is not raises :class:`ResultsFileError`, naming
the file; a folder or file that is missing, :class:`MissingFileError`.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from blocks.engine.untrusted_files import (
    MissingFileError,
    UntrustedFileError,
    UntrustedFolder,
    size_text,
)
from blocks.engine.zip_directory import ZipDirectoryError, count_entries

__all__ = [
    "DEFAULT_LIMITS",
    "MissingFileError",
    "MissingResultsError",
    "ReadLimits",
    "ResultsFileError",
    "UntrustedFileError",
    "json_kind",
    "read_metadata",
    "read_npz",
    "read_results_files",
    "results_shape",
]

#: The files of a results folder that :meth:`Results.load` reads.
NPZ_FILE, METADATA_FILE = "results.npz", "metadata.json"
#: The key of metadata.json that lists a long run's rows files instead of a results.npz.
ROWS_KEY = "row_files"


class ResultsFileError(UntrustedFileError):
    """A results file that is not what a run writes, or is not read at all (a link, a device,
    a FIFO, a file over its cap); the message names the file."""


class MissingResultsError(ResultsFileError, MissingFileError):
    """No such results folder, or it lacks results.npz (also a ``FileNotFoundError``)."""


@contextmanager
def _results_errors() -> Iterator[None]:
    """Refusals of :mod:`untrusted_files` raised as the errors of reading results."""
    try:
        yield
    except ResultsFileError:
        raise
    except MissingFileError as exc:
        raise MissingResultsError(str(exc)) from None
    except UntrustedFileError as exc:
        raise ResultsFileError(str(exc)) from None


@dataclass(frozen=True)
class ReadLimits:
    """Caps on what :meth:`Results.load` reads, checked before anything is inflated.

    A results.npz is a zip: a few megabytes can declare (and inflate to)
    gigabytes, so the declared sizes in the zip's headers are checked first,
    and the number of arrays before the zip's directory is read.
    """

    max_arrays: int = 10_000
    max_array_bytes: int = 1 << 30  # one array, uncompressed
    max_total_bytes: int = 2 << 30  # all arrays, uncompressed
    max_metadata_bytes: int = 16 << 20
    max_directory_bytes: int = 64 << 20  # the zip's table of contents
    #: One rows file of a long run (memory-mapped, so its size costs no memory; 1 TiB).
    max_rows_file_bytes: int = 1 << 40

    def describe(self, what: str) -> str:
        """The cap on ``what`` in words, for an error message."""
        caps = {
            "arrays": f"{self.max_arrays} arrays",
            "array": f"{size_text(self.max_array_bytes)} per array",
            "total": f"{size_text(self.max_total_bytes)} in all",
            "metadata": f"{size_text(self.max_metadata_bytes)}",
            "directory": f"{size_text(self.max_directory_bytes)}",
        }
        return caps[what]

    @property
    def max_npz_bytes(self) -> int:
        """Largest results.npz file read: its arrays, their headers and the zip's own records."""
        return self.max_total_bytes + self.max_directory_bytes + self.max_arrays * (64 << 10)


#: The caps :meth:`Results.load` applies unless given others.
DEFAULT_LIMITS = ReadLimits()

#: Kinds of numpy dtypes a results array may have: booleans, integers, floats.
_NUMBER_KINDS = "biuf"

#: Bytes of an array read at a time: a zip member's reader fills a request through a temporary
#: copy of it, so one request for a whole 1 GiB array would cost 2 GiB.
_READ_CHUNK = 16 << 20


#: Reads the arrays of a folder of rows files: (folder, checked metadata, limits, a function
#: that opens a file of the folder by name) -> arrays (``results_rows.read_row_files``).
RowsReader = Callable[[Path, dict[str, Any], "ReadLimits", Callable[[str], BinaryIO]], dict]


def read_results_files(
    directory: str | os.PathLike[str], limits: ReadLimits, read_rows: RowsReader | None = None
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The arrays of ``directory``'s run and its metadata.json (``{}`` if it has none).

    The arrays are results.npz's; or, where there is none and the metadata lists
    ``row_files`` (a long run: :mod:`blocks.engine.results_rows`), what ``read_rows``
    reads from the rows files, each opened as a file of the folder within
    ``limits.max_rows_file_bytes``. Everything is read through one handle on the
    folder, so it comes from the same folder even if its path is moved or replaced
    meanwhile.
    """
    with _results_errors(), UntrustedFolder(directory) as folder:
        meta = _read_metadata(folder, limits) if folder.exists(METADATA_FILE) else {}
        if read_rows is not None and ROWS_KEY in meta and not folder.exists(NPZ_FILE):
            cap = limits.max_rows_file_bytes
            arrays = read_rows(folder.path, meta, limits, lambda name: folder.open(name, cap))
        else:
            arrays = _read_npz(folder, limits)
    return arrays, meta


def read_npz(path: str | os.PathLike[str], limits: ReadLimits) -> dict[str, np.ndarray]:
    """The arrays of the results.npz file ``path``, each read after its declared size and
    header are checked (the file itself must be a regular file: see :mod:`untrusted_files`)."""
    file = Path(path)
    with _results_errors(), UntrustedFolder(file.parent) as folder:
        return _read_npz(folder, limits, file.name)


def read_metadata(path: str | os.PathLike[str], limits: ReadLimits) -> dict[str, Any]:
    """The JSON object of the metadata.json file ``path``, refused if too big, too deep or not
    an object."""
    file = Path(path)
    with _results_errors(), UntrustedFolder(file.parent) as folder:
        return _read_metadata(folder, limits, file.name)


def _read_npz(
    folder: UntrustedFolder, limits: ReadLimits, name: str = NPZ_FILE
) -> dict[str, np.ndarray]:
    path = folder.path / name
    with folder.open(name, limits.max_npz_bytes) as file:
        try:
            _check_directory(path, file, limits)
            with zipfile.ZipFile(file) as archive:
                infos = archive.infolist()
                _check_declared_sizes(path, infos, limits)
                arrays: dict[str, np.ndarray] = {}
                for info in infos:
                    array_name = info.filename.removesuffix(".npy")
                    if array_name in arrays:
                        raise ResultsFileError(f"{path}: holds two arrays named {array_name!r}")
                    arrays[array_name] = _read_array(path, archive, info)
        except ResultsFileError:
            raise
        except (
            zipfile.BadZipFile,
            zipfile.LargeZipFile,
            EOFError,
            NotImplementedError,
            ValueError,
        ):
            raise ResultsFileError(f"{path} is not a results file of `blocks run`") from None
    return arrays


def _check_directory(path: Path, file: BinaryIO, limits: ReadLimits) -> None:
    """Refuse a zip that lists more arrays, or has a bigger directory, than the caps, before
    :mod:`zipfile` makes an object of every entry (see :mod:`zip_directory`)."""
    try:
        count_entries(file, max_entries=limits.max_arrays, max_bytes=limits.max_directory_bytes)
    except ZipDirectoryError as exc:
        if exc.lying:
            raise ResultsFileError(
                f"{path}: declares {exc.found} arrays but lists more than the cap of "
                f"{limits.describe('arrays')}"
            ) from None
        if exc.what == "entries":
            raise ResultsFileError(
                f"{path}: holds {exc.found} arrays, more than the cap of "
                f"{limits.describe('arrays')}"
            ) from None
        raise ResultsFileError(
            f"{path}: its table of contents is {size_text(exc.found)}, more than the cap "
            f"of {limits.describe('directory')}"
        ) from None


def _check_declared_sizes(path: Path, infos: list[zipfile.ZipInfo], limits: ReadLimits) -> None:
    if len(infos) > limits.max_arrays:
        raise ResultsFileError(
            f"{path}: holds {len(infos)} arrays, more than the cap of {limits.describe('arrays')}"
        )
    total = 0
    for info in infos:
        if not info.filename.endswith(".npy"):
            raise ResultsFileError(f"{path}: holds {info.filename!r}, which is not an array")
        if info.file_size > limits.max_array_bytes:
            raise ResultsFileError(
                f"{path}: array {info.filename!r} inflates to {size_text(info.file_size)}, "
                f"more than the cap of {limits.describe('array')}"
            )
        total += info.file_size
    if total > limits.max_total_bytes:
        raise ResultsFileError(
            f"{path}: its arrays inflate to {size_text(total)}, "
            f"more than the cap of {limits.describe('total')}"
        )


def _read_array(path: Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> np.ndarray:
    """One ``.npy`` member: a numeric array whose header agrees with its declared size."""
    from numpy.lib import format as npy

    with archive.open(info) as f:
        version = npy.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = npy.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, fortran, dtype = npy.read_array_header_2_0(f)
        else:
            raise ResultsFileError(f"{path}: array {info.filename!r} has an unknown format")
        if dtype.hasobject or dtype.kind not in _NUMBER_KINDS or dtype.fields is not None:
            raise ResultsFileError(f"{path}: array {info.filename!r} holds {dtype}, not numbers")
        nbytes = math.prod(shape) * dtype.itemsize
        if nbytes != info.file_size - f.tell():
            raise ResultsFileError(
                f"{path}: array {info.filename!r} declares shape {shape}, "
                "which does not match its size"
            )
        array = np.empty(shape, dtype=dtype, order="F" if fortran else "C")
        view = memoryview(array.reshape(-1, order="A")).cast("B") if nbytes else b""
        got = 0
        while got < nbytes:
            n = f.readinto(view[got : got + _READ_CHUNK])  # zipfile reads a whole request at once
            if not n:
                raise ResultsFileError(f"{path}: array {info.filename!r} is cut short")
            got += n
    return array


def _read_metadata(
    folder: UntrustedFolder, limits: ReadLimits, name: str = METADATA_FILE
) -> dict[str, Any]:
    path = folder.path / name
    data = folder.read(name, limits.max_metadata_bytes)
    try:
        meta = json.loads(data)
    except RecursionError:
        raise ResultsFileError(f"{path}: is nested too deeply") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResultsFileError(f"{path} is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ResultsFileError(f"{path}: holds {json_kind(meta)}, not a JSON object")
    status = meta.get("status", "completed")
    if not isinstance(status, str):
        raise ResultsFileError(f"{path}: status: expected a string, got {json_kind(status)}")
    members = meta.get("members")
    if members is not None and (type(members) is not int or members < 1):
        raise ResultsFileError(
            f"{path}: members: expected a positive integer or null, got {json_kind(members)}"
        )
    return meta


def results_shape(
    arrays: dict[str, np.ndarray], meta: dict[str, Any], folder: Path
) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray], int | None]:
    """``t``, the signals, their time bases and the member count, checked to fit together."""
    npz = folder / "results.npz"
    t = arrays.pop("t", None)
    if t is None or t.ndim != 1:
        raise ResultsFileError(f"{npz}: has no time array t of one dimension")
    members = meta.get("members")
    times: dict[str, np.ndarray] = {}
    signals: dict[str, np.ndarray] = {}
    for key, value in arrays.items():
        (times if key.startswith("t@") else signals)[key.removeprefix("t@")] = value
    for name in times.keys() - signals.keys():
        raise ResultsFileError(f"{npz}: holds a time base t@{name} but no signal {name}")
    for name, values in signals.items():
        own = times.get(name, t)
        want = 2 if members is None else 3
        if own.ndim != 1 or values.ndim != want or values.shape[-2] != len(own):
            shape = "(samples, width)" if members is None else f"({members}, samples, width)"
            raise ResultsFileError(
                f"{npz}: signal {name!r} has shape {values.shape}, not {shape} "
                f"with {len(own)} samples"
            )
        if members is not None and values.shape[0] != members:
            raise ResultsFileError(
                f"{npz}: signal {name!r} has {values.shape[0]} members; "
                f"{folder / 'metadata.json'} says {members}"
            )
    return t, signals, {k: times.get(k, t) for k in signals}, members


def json_kind(value: object) -> str:
    """What a JSON value is, in words (``a list``, ``the number 3``), for error messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, int | float):
        return f"the number {value!r}"[:60]
    if isinstance(value, str):
        return f"the string {value[:40]!r}"
    return {dict: "an object", list: "a list"}.get(type(value), type(value).__name__)
