"""Reading results that may come from anywhere: caps checked before anything is inflated.

A results folder is ordinary files that anyone can hand over, so nothing in them
is trusted. A results.npz is a zip, where a few megabytes can declare (and
inflate to) gigabytes: its headers are checked against :class:`ReadLimits`
first, each array is read as plain numbers (nothing is unpickled), and the
arrays and metadata.json are checked to have the shapes a run writes. What is
not raises :class:`ResultsFileError`, naming the file.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from blocks.errors import BlocksError


class ResultsFileError(BlocksError, ValueError):
    """A results file that is not what a run writes; the message names the file."""


@dataclass(frozen=True)
class ReadLimits:
    """Caps on what :meth:`Results.load` reads, checked before anything is inflated.

    A results.npz is a zip: a few megabytes can declare (and inflate to)
    gigabytes, so the declared sizes in the zip's headers are checked first.
    """

    max_arrays: int = 10_000
    max_array_bytes: int = 1 << 30  # one array, uncompressed
    max_total_bytes: int = 2 << 30  # all arrays, uncompressed
    max_metadata_bytes: int = 16 << 20

    def describe(self, what: str) -> str:
        """The cap on ``what`` in words, for an error message."""
        caps = {
            "arrays": f"{self.max_arrays} arrays",
            "array": f"{_size(self.max_array_bytes)} per array",
            "total": f"{_size(self.max_total_bytes)} in all",
            "metadata": f"{_size(self.max_metadata_bytes)}",
        }
        return caps[what]


#: The caps :meth:`Results.load` applies unless given others.
DEFAULT_LIMITS = ReadLimits()

#: Kinds of numpy dtypes a results array may have: booleans, integers, floats.
_NUMBER_KINDS = "biuf"


def read_npz(path: Path, limits: ReadLimits) -> dict[str, np.ndarray]:
    """The arrays of a results.npz, each read after its declared size and header are checked."""
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
            _check_declared_sizes(path, infos, limits)
            arrays: dict[str, np.ndarray] = {}
            for info in infos:
                name = info.filename.removesuffix(".npy")
                if name in arrays:
                    raise ResultsFileError(f"{path}: holds two arrays named {name!r}")
                arrays[name] = _read_array(path, archive, info)
    except ResultsFileError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, NotImplementedError, ValueError):
        raise ResultsFileError(f"{path} is not a results file of `blocks run`") from None
    return arrays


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
                f"{path}: array {info.filename!r} inflates to {_size(info.file_size)}, "
                f"more than the cap of {limits.describe('array')}"
            )
        total += info.file_size
    if total > limits.max_total_bytes:
        raise ResultsFileError(
            f"{path}: its arrays inflate to {_size(total)}, "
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
            n = f.readinto(view[got:])
            if not n:
                raise ResultsFileError(f"{path}: array {info.filename!r} is cut short")
            got += n
    return array


def read_metadata(path: Path, limits: ReadLimits) -> dict[str, Any]:
    """The JSON object of a metadata.json, refused if too big, too deep or not an object."""
    size = path.stat().st_size
    if size > limits.max_metadata_bytes:
        raise ResultsFileError(
            f"{path}: is {_size(size)}, more than the cap of {limits.describe('metadata')}"
        )
    try:
        meta = json.loads(path.read_bytes())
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


def _size(n: int) -> str:
    """A byte count in words: ``512 bytes``, ``16 MiB``, ``4.5 GiB``."""
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} bytes"
