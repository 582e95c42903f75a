"""Results of a run: time and recorded signals as numpy arrays, saved as one folder.

Each recorded signal is named by its source ``block.port``. In a single run its
array has shape (T, width); in a run of N members, (N, T, width), so that
``results[name][i]`` is what the single run of member i gives.

A results folder holds one run: :func:`replacing` writes every file of a save
into a fresh sibling folder and swaps it in whole. Reading trusts nothing in the
files (:class:`ReadLimits`): a results folder may come from anywhere.
"""

from __future__ import annotations

import csv
import ctypes
import errno
import io
import json
import math
import os
import platform
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from blocks.errors import BlocksError

try:
    import fcntl
except ImportError:  # not POSIX: saves take no locks and sweep nothing
    fcntl = None  # type: ignore[assignment]

if TYPE_CHECKING:
    from blocks.engine.schedule import ExecutionPlan

#: Distributions whose versions go into metadata.json.
_VERSIONED = ("blocks", "numpy", "scipy", "control", "fmpy", "PyYAML", "matplotlib")


@dataclass
class Results:
    """Recorded signals of one run.

    ``t`` (s) is the time base of the first recorder; ``times`` gives each
    signal's own time base (the same array unless recorders run at other rates).
    ``status`` is ``"completed"``, ``"interrupted"`` (Ctrl-C) or ``"failed"``.
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    times: dict[str, np.ndarray]
    metadata: dict[str, Any] = field(default_factory=dict)
    status: str = "completed"
    members: int | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.signals:
            known = ", ".join(self.signals) or "(none)"
            raise KeyError(f"no recorded signal {name!r}; recorded are {known}")
        return self.signals[name]

    def __contains__(self, name: object) -> bool:
        return name in self.signals

    def member(self, i: int) -> Results:
        """The results of member ``i`` alone, shaped as a single run's."""
        if self.members is None:
            raise ValueError("these are the results of a single run")
        return Results(
            t=self.t,
            signals={k: v[i] for k, v in self.signals.items()},
            times=self.times,
            metadata=self.metadata,
            status=self.status,
        )

    # -- files --------------------------------------------------------------------------------

    def save(self, directory: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``results.npz``, ``results.csv`` and ``metadata.json`` as ``directory``.

        The folder holds one run: the files are written into a fresh sibling
        folder, which then replaces ``directory`` whole (see :func:`replacing`), so a
        reader sees the old run or the new one, never a mix, and a failed save
        leaves the old run as it was. A folder that holds files no run writes is
        refused (:class:`ResultsFolderError`) rather than replaced. Signals on
        another time base than ``t`` go into the npz with their own time array
        ``t@<signal>`` and are left out of the CSV.
        """
        with replacing(directory) as staging:
            written = self.write_into(staging)
        return {key: Path(directory) / path.name for key, path in written.items()}

    def write_into(self, folder: Path) -> dict[str, Path]:
        """Write the three files into ``folder`` (a staging folder of :func:`replacing`)."""
        arrays: dict[str, np.ndarray] = {"t": self.t}
        for name, values in self.signals.items():
            arrays[name] = values
            if not _same_times(self.times[name], self.t):
                arrays[f"t@{name}"] = self.times[name]
        npz = folder / "results.npz"
        with open(npz, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        meta = json.dumps(self.metadata | {"status": self.status}, indent=2, default=repr)
        return {
            "npz": npz,
            "csv": write_new(folder / "results.csv", self.to_csv().encode()),
            "metadata": write_new(folder / "metadata.json", meta.encode()),
        }

    def to_csv(self) -> str:
        """The signals on the main time base as CSV: ``t``, then ``block.port[i]`` columns.

        Member runs name columns ``block.port[member][i]``.
        """
        columns = [("t", self.t)]
        for name, values in self.signals.items():
            if not _same_times(self.times[name], self.t):
                continue
            if self.members is None:
                columns += [(f"{name}[{i}]", values[:, i]) for i in range(values.shape[1])]
            else:
                for m in range(values.shape[0]):
                    columns += [
                        (f"{name}[{m}][{i}]", values[m, :, i]) for i in range(values.shape[2])
                    ]
        text = io.StringIO()
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow([c[0] for c in columns])
        data = np.column_stack([c[1] for c in columns]) if columns else np.zeros((0, 0))
        rows = data.astype(float).tolist()  # Python floats: repr round-trips each exactly
        text.writelines(",".join(map(repr, row)) + "\n" for row in rows)
        return text.getvalue()

    @classmethod
    def load(cls, directory: str | os.PathLike[str], limits: ReadLimits | None = None) -> Results:
        """Read results written by :meth:`save`, trusting nothing in the files.

        The npz is read member by member after its zip headers are checked against
        ``limits`` (nothing is inflated beyond them, nothing is unpickled), and the
        arrays and metadata are checked to have the shapes a run writes. Anything
        else raises :class:`ResultsFileError` naming the file; a missing file,
        ``OSError``.
        """
        limits = limits or DEFAULT_LIMITS
        d = Path(directory)
        arrays = read_npz(d / "results.npz", limits)
        meta_path = d / "metadata.json"
        meta = read_metadata(meta_path, limits) if meta_path.exists() else {}
        t, signals, times, members = results_shape(arrays, meta, d)
        return cls(
            t=t,
            signals=signals,
            times=times,
            metadata=meta,
            status=meta.get("status", "completed"),
            members=members,
        )


def write_atomic(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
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


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _same_times(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b))


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    versions = {"python": platform.python_version()}
    for dist in _VERSIONED:
        try:
            versions[dist] = importlib_metadata.version(dist)
        except importlib_metadata.PackageNotFoundError:
            versions[dist] = "not installed"
    return versions


def _columns(log: list[tuple], members: int | None, n_components: int) -> np.ndarray:
    """Recorder rows ``(k, c0, c1, ...)`` as an array (T, 1 + n) or (N, T, 1 + n)."""
    if hasattr(log, "to_array"):  # a RecordLog of the engine: rows and whole blocks of rows
        return log.to_array(members, n_components)
    if members is None:
        if not log:
            return np.zeros((0, 1 + n_components))
        return np.asarray(log, dtype=float)
    out = np.empty((members, len(log), 1 + n_components))
    for j, row in enumerate(log):
        for i, comp in enumerate(row):
            out[:, j, i] = comp
    return out


def build_results(
    *,
    plan: ExecutionPlan,
    logs: dict[str, list],
    wall_time: float,
    status: str,
    duration: float,
    metadata: dict[str, Any],
    error: str | None,
) -> Results:
    """Assemble the recorders' logs into :class:`Results` with their metadata."""
    members = plan.backend.members
    signals: dict[str, np.ndarray] = {}
    times: dict[str, np.ndarray] = {}
    first_t: np.ndarray | None = None
    for name in plan.recorders:
        recorder = plan.diagram.blocks[name]
        log = logs.get(name, [])
        data = _columns(log, members, sum(recorder.widths))
        ticks = data[..., 0] if members is None else data[0, :, 0]
        t = ticks * plan.base_step
        if first_t is None:
            first_t = t
        lo = 1
        for signal, width in zip(recorder.signals, recorder.widths, strict=True):
            key = f"{name}.{signal}" if signal in signals else signal
            signals[key] = np.ascontiguousarray(data[..., lo : lo + width])
            times[key] = t
            lo += width
    meta = {
        "diagram": plan.diagram.name,
        "diagram_sha256": plan.diagram.fingerprint(),
        "base_step": plan.base_step,
        "duration": duration,
        "members": members,
        "wall_time_s": wall_time,
        "versions": package_versions(),
        "error": error,
    } | metadata
    return Results(
        t=first_t if first_t is not None else np.zeros(0),
        signals=signals,
        times=times,
        metadata=meta,
        status=status,
        members=members,
    )


# -- reading untrusted files -------------------------------------------------------------------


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
        raise ResultsFileError(f"{path}: holds {_json_kind(meta)}, not a JSON object")
    status = meta.get("status", "completed")
    if not isinstance(status, str):
        raise ResultsFileError(f"{path}: status: expected a string, got {_json_kind(status)}")
    members = meta.get("members")
    if members is not None and (type(members) is not int or members < 1):
        raise ResultsFileError(
            f"{path}: members: expected a positive integer or null, got {_json_kind(members)}"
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


def _json_kind(value: object) -> str:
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


# -- one run per folder --------------------------------------------------------------------------


class ResultsFolderError(BlocksError, ValueError):
    """A folder that a save may not replace whole (it holds other files, or cannot be swapped)."""


#: The files of a run besides its PNG plots: what :meth:`Results.save` and ``blocks run`` write.
RUN_FILES = frozenset({"results.npz", "results.csv", "metadata.json", "diagram.yaml"})

#: Names of a save's staging folder and of an old run moved aside: ``.NAME.saving-XXXX``.
_STAGING, _ASIDE = "saving-", "old-"

#: ``renameat2`` flag that swaps two paths in one step (Linux 3.15+, ext4, xfs, btrfs, tmpfs).
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def is_run_file(name: str) -> bool:
    """Whether a folder entry is one a run writes, or a temporary file that older versions
    left when killed while writing one (``.results.npz.XXXX.tmp``)."""
    if name in RUN_FILES or (name.endswith(".png") and not name.startswith(".")):
        return True
    if not (name.startswith(".") and name.endswith(".tmp")):
        return False
    written = name[1:].rsplit(".", 2)[0]
    return is_run_file(written) and not written.startswith(".")


def check_replaceable(folder: str | os.PathLike[str]) -> Path:
    """The real path of ``folder`` if a save may replace it whole; else ResultsFolderError.

    A save writes beside the folder and swaps it in, so the parent must be
    writable, and the folder must hold nothing but a run's files (anything else
    would be deleted with the old run). The current folder and the root cannot
    be swapped. Called by ``blocks run`` before a run, so that no run is lost.
    """
    given = Path(folder)
    target = Path(os.path.realpath(given))
    if target.parent == target:
        raise ResultsFolderError(f"{given}: the root folder cannot hold results; give a folder")
    try:
        here = Path(os.path.realpath(os.getcwd()))
    except FileNotFoundError:  # the current folder was deleted: it contains nothing
        here = None
    if here is not None and (here == target or target in here.parents):
        raise ResultsFolderError(
            f"{given}: is the current folder (or holds it), which a save cannot replace; "
            "give a folder inside it, e.g. results"
        )
    if target.is_dir():
        if os.path.ismount(target):
            raise ResultsFolderError(f"{given}: is a mount point, which a save cannot replace")
        with os.scandir(target) as entries:
            for entry in entries:
                if not is_run_file(entry.name) or not entry.is_file(follow_symlinks=False):
                    raise ResultsFolderError(
                        f"{given}: holds {entry.name!r}, which is not a file of a run; a save "
                        "replaces the folder whole, so give an empty folder or one of results"
                    )
    elif target.exists():
        raise ResultsFolderError(f"{given}: is a file, not a folder")
    if not target.parent.is_dir():
        raise ResultsFolderError(f"{given}: its parent folder {target.parent} does not exist")
    if not os.access(target.parent, os.W_OK | os.X_OK):
        raise ResultsFolderError(
            f"{given}: its parent folder {target.parent} is not writable, and a save "
            "writes a new folder beside it"
        )
    return target


@contextmanager
def replacing(
    folder: str | os.PathLike[str], on_swapped: Callable[[], None] | None = None
) -> Iterator[Path]:
    """A fresh, empty staging folder beside ``folder``; a clean exit swaps it in for ``folder``.

    What is written into the staging folder replaces ``folder`` whole, in one
    step where the file system can swap two folders (``renameat2``), else by
    moving the old folder aside and the new one in. A reader never sees files
    of two runs together; an exception (a full disk, Ctrl-C) before the swap
    removes the staging folder and leaves ``folder`` as it was. Of two saves at
    once the last to finish wins whole. The staging folders of saves that were
    killed are removed by the next save into the same parent. ``on_swapped`` is
    called as soon as the new folder is in place (before the old one is
    removed), for a caller that must tell an exception before the swap from one
    after it.
    """
    Path(os.path.realpath(folder)).parent.mkdir(parents=True, exist_ok=True)
    target = check_replaceable(folder)
    parent_fd = os.open(target.parent, os.O_RDONLY | os.O_DIRECTORY)
    try:
        _lock_parent_and_sweep(parent_fd, target)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.{_STAGING}", dir=target.parent))
        try:
            mode = target.stat().st_mode & 0o7777 if target.is_dir() else 0o777 & ~_umask()
            os.chmod(staging, mode)
            yield staging
            _recheck(folder, staging)
            _fsync_folder(staging)
            _swap_in(staging, target, on_swapped)
            os.fsync(parent_fd)
        except BaseException:
            _remove(staging)
            raise
    finally:
        os.close(parent_fd)  # releases the lock


def _recheck(folder: str | os.PathLike[str], staging: Path) -> None:
    """Check ``folder`` again before the swap (files may have been put there since).

    If it may no longer be replaced, the new run is not thrown away: the
    staging folder is renamed to a visible ``NAME.unsaved-XXXX`` beside it.
    """
    try:
        check_replaceable(folder)
    except ResultsFolderError as exc:
        kept = staging.with_name(staging.name.lstrip(".").replace(_STAGING, "unsaved-", 1))
        os.rename(staging, kept)
        raise ResultsFolderError(f"{exc}; the new run was kept in {kept}") from None


def _lock_parent_and_sweep(parent_fd: int, target: Path) -> None:
    """Hold a shared lock on the parent while saving; tidy what killed saves left, first.

    A save holds the parent folder's lock shared from before it makes its
    staging folder until it has swapped it in, so whoever gets the lock
    exclusive knows that every staging folder there is left from a killed save.
    """
    if fcntl is None:
        return
    try:
        fcntl.flock(parent_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:  # another save is under way: its staging folder is live
        pass
    except OSError:  # a file system without locks: leave leftovers alone
        return
    else:
        _tidy(target)
    fcntl.flock(parent_fd, fcntl.LOCK_SH)


def recover(folder: str | os.PathLike[str]) -> None:
    """Tidy what saves killed into ``folder`` left beside it, as the next save would.

    Where the file system cannot swap two folders in one step, a save killed
    between its two renames leaves no ``folder``, the old run moved aside: it
    is put back. Dead staging folders are removed. Nothing is done while a
    save into the same parent folder is under way.
    """
    if fcntl is None:
        return
    target = Path(os.path.realpath(folder))
    parent_fd = os.open(target.parent, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(parent_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        _tidy(target)
    except BlockingIOError:
        pass
    finally:
        os.close(parent_fd)


def _tidy(target: Path) -> None:
    """Under the parent's exclusive lock: put back a run left aside, remove dead folders."""

    def left(kind: str) -> list[Path]:
        prefix = f".{target.name}.{kind}"
        return [p for p in target.parent.iterdir() if p.name.startswith(prefix)]

    aside = sorted(left(_ASIDE), key=lambda p: p.stat().st_mtime, reverse=True)
    if aside and not target.exists():  # killed between its two renames: the old run is whole
        os.rename(aside.pop(0), target)
    for path in [*aside, *left(_STAGING)]:
        _remove(path)


def _swap_in(staging: Path, target: Path, on_swapped: Callable[[], None] | None) -> None:
    """Put ``staging`` at ``target`` and remove the run it replaces."""
    swapped = on_swapped or (lambda: None)
    aside = staging.with_name(staging.name.replace(_STAGING, _ASIDE, 1))
    for _ in range(100):  # only other saves swapping at the same moment make it loop
        if target.exists() and _exchange(staging, target):
            swapped()
            _remove(staging)  # the old run, now under the staging name
            return
        try:
            os.rename(staging, target)  # no folder there, or an empty one
            swapped()
            return
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
        try:  # no exchange on this file system: old run aside, new run in
            os.rename(target, aside)
        except FileNotFoundError:
            continue
        try:
            os.rename(staging, target)
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                os.rename(aside, target)
                raise
        if not staging.exists():
            swapped()
            _remove(aside)
            return
        _remove(aside)
    raise ResultsFolderError(f"{target}: other saves kept replacing it; this one gave up")


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step; False where the system or the file system cannot."""
    renameat2 = getattr(_libc(), "renameat2", None)
    if renameat2 is None:
        return False
    result = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if result == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.ENOENT, errno.EXDEV):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _libc() -> ctypes.CDLL | None:
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None


def _fsync_folder(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _remove(folder: Path) -> None:
    """Remove a staging or old folder, quietly if it is gone already (a sweep took it)."""
    shutil.rmtree(folder, ignore_errors=True)


def link_run_files(source: str | os.PathLike[str], staging: Path) -> list[str]:
    """Hard-link the run files of ``source`` (not its PNGs) into ``staging``; their names.

    Linked through one handle on the folder, so that all come from one run even
    if ``source`` is replaced meanwhile (then ResultsFolderError: try again).
    A run's files are never changed in place, so the links share nothing that
    will change. Where links are refused (another file system), the files are copied.
    """
    fd = os.open(source, os.O_RDONLY | os.O_DIRECTORY)
    try:
        names = sorted(name for name in os.listdir(fd) if name in RUN_FILES)
        for name in names:
            try:
                os.link(name, staging / name, src_dir_fd=fd, follow_symlinks=False)
            except FileNotFoundError:
                raise ResultsFolderError(
                    f"{source}: was replaced while being read; try again"
                ) from None
            except OSError:
                source_fd = os.open(name, os.O_RDONLY, dir_fd=fd)
                with open(source_fd, "rb") as src, open(staging / name, "wb") as dst:
                    shutil.copyfileobj(src, dst)
    finally:
        os.close(fd)
    return names
