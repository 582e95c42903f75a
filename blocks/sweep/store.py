"""A sweep's results on disk: Zarr arrays written chunk by chunk, and a marker per chunk done.

A store is a folder::

    OUT/plan.json          the plan (its fingerprint, dimensions, chunking), written first
    OUT/sweep.zarr/        Zarr (v3): per member the swept parameters and the metrics,
                           and each kept signal as member x t x width; NaN until written
    OUT/chunks/000012.json a chunk's marker: its members, their errors, its time, and
                           each Zarr file of its data with the size and digest written

:meth:`SweepStore.write` writes a chunk's region of every array, then its
marker, atomically (a temporary file renamed into place). A chunk is done when
its marker is there and its data is: every Zarr file the marker lists is a
regular file of the size written (and, when a sweep resumes, of the contents
written). A sweep stopped or killed in the middle of a write leaves that chunk
without a marker, a Zarr file deleted or cut short later leaves its chunks
with data missing (:meth:`SweepStore.missing`; their members read as not done,
with an error saying so), and :meth:`SweepStore.pending` gives both again
(their regions are written again whole). Zarr (``LocalStore``) writes each of
its files atomically too, so where a chunk written and one being written share
a Zarr chunk (a structural group of members ends inside it), the file is the
old one or the new one, and both hold the written chunk; such a file is judged
by the marker that wrote it last.

:meth:`SweepStore.dataset` reads the results as an xarray Dataset (lazily:
nothing is loaded until asked for), with the member errors from the markers;
:func:`to_grid` reshapes it from ``member`` to the sweep's dimensions.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import stat
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from blocks.errors import BlocksError
from blocks.sweep.chunk import ChunkResult
from blocks.sweep.plan import PLAN_VERSION, Chunking, SweepPlan

if TYPE_CHECKING:
    import xarray as xr

PLAN_FILE = "plan.json"
ZARR = "sweep.zarr"
MARKERS = "chunks"
#: Members per Zarr chunk of the coordinates (written once, at creation: 2 MB a block).
COORDINATE_BLOCK = 1 << 18


class SweepStoreError(BlocksError, ValueError):
    """A folder that is not this sweep's store: another sweep's, not a store, or not writable."""


class SweepStore:
    """The results of one sweep plan in folder ``path``; see the module's docstring.

    Made by :meth:`create` (a new store) or :meth:`open` (an existing one); only
    one process writes to a store at a time (the client of a distributed sweep).
    """

    def __init__(self, path: Path, plan: dict[str, Any]) -> None:
        self.path = path
        #: The plan as :meth:`SweepPlan.describe` gave it when the store was made.
        self.plan = plan
        self._sequence: int | None = None

    @property
    def fingerprint(self) -> str:
        return self.plan["fingerprint"]

    @property
    def chunking(self) -> Chunking:
        """How the sweep's members are cut into chunks (their boundaries, by chunk index)."""
        c = self.plan["chunking"]
        return Chunking(int(c["members"]), int(c["group"]), int(c["chunk"]))

    # -- making and opening ---------------------------------------------------------------

    @classmethod
    def create(cls, out: str | os.PathLike[str], plan: SweepPlan) -> SweepStore:
        """A new store for ``plan`` in folder ``out`` (made if missing; it must be empty).

        Every array is made with its full shape and NaN in it; the swept
        parameters' values per member are written at once. SweepStoreError if
        ``out`` holds anything (a store of a sweep is continued with :meth:`open`).
        """
        import zarr

        path = Path(out)
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            what = "a sweep's store" if (path / PLAN_FILE).exists() else "files"
            raise SweepStoreError(f"{path} holds {what}; give an empty or new folder")
        path.mkdir(parents=True, exist_ok=True)
        described = plan.describe()
        members = plan.members
        chunk = max(1, plan.chunking.largest)
        root = zarr.open_group(path / ZARR, mode="w", zarr_format=3)
        root.attrs.update(
            {
                "fingerprint": plan.fingerprint,
                "diagram": plan.diagram_path,
                "duration": plan.duration,
                "dimensions": described["dimensions"],
                "sampled": plan.sampled,
                "structural": plan.structural,
                "metrics": described["metrics"],
            }
        )
        _coordinates(root, plan, chunk)
        for name in plan.metrics:
            _empty(root, name, (members,), ("member",), (chunk,))
        if plan.widths:
            _array(root, "t", plan.t, ("t",), (max(1, len(plan.t)),), {"units": "s"})
        for name, width in plan.widths.items():
            shape = (members, len(plan.t), width)
            _empty(root, name, shape, ("member", "t", f"{name}_dim"), (chunk, len(plan.t), width))
        (path / MARKERS).mkdir()
        _write_atomic(path / PLAN_FILE, json.dumps(described, indent=1).encode())
        return cls(path, described)

    @classmethod
    def open(cls, out: str | os.PathLike[str], plan: SweepPlan | None = None) -> SweepStore:
        """The store in folder ``out``; SweepStoreError if it is none, or (``plan``) another's."""
        path = Path(out)
        try:
            described = json.loads((path / PLAN_FILE).read_text(encoding="utf-8"))
        except FileNotFoundError as exc:
            raise SweepStoreError(f"{path} holds no sweep (no {PLAN_FILE})") from exc
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise SweepStoreError(f"{path / PLAN_FILE} cannot be read: {exc}") from exc
        if not isinstance(described, dict) or described.get("version") != PLAN_VERSION:
            raise SweepStoreError(f"{path} holds a sweep of another version of blocks")
        if not (path / ZARR).is_dir():
            raise SweepStoreError(f"{path} holds no {ZARR}: not a whole sweep store")
        store = cls(path, described)
        if plan is not None:
            store.check(plan)
        return store

    def check(self, plan: SweepPlan) -> None:
        """SweepStoreError unless this store holds ``plan``'s sweep (the same fingerprint)."""
        if plan.fingerprint == self.fingerprint:
            return
        mine = self.plan
        said = []
        if mine.get("members") != plan.members:
            said.append(f"{mine.get('members')} members, this sweep {plan.members}")
        if mine.get("dimensions") != [[n, s] for n, s in plan.dimensions]:
            said.append("other dimensions")
        if mine.get("chunking") != plan.chunking.describe():
            said.append("other chunks")
        before = mine.get("files") or {}
        changed = [p for p, d in plan.files.items() if p in before and before[p] != d]
        if changed:
            said.append(f"{', '.join(changed)} changed since it was made")
        detail = "; ".join(said) or (
            "another diagram, files it reads, overrides, duration, metrics or kept signals"
        )
        raise SweepStoreError(
            f"{self.path} holds another sweep ({detail}): give another folder, or the sweep's own"
        )

    # -- progress -------------------------------------------------------------------------

    def marked(self) -> list[int]:
        """The chunks whose marker is written, in order (their data is checked by :meth:`done`)."""
        names = os.listdir(self.path / MARKERS)
        found = [int(n[:-5]) for n in names if n.endswith(".json") and n[:-5].isdigit()]
        return sorted(i for i in found if i < self.chunking.count)

    def done(self, *, deep: bool = False) -> list[int]:
        """The chunks written whole: a marker, and every Zarr file of their data as written
        (there, a regular file, of its size; ``deep``: of its contents too), in order."""
        missing = self.missing(deep=deep)
        return [i for i in self.marked() if i not in missing]

    def missing(self, *, deep: bool = False) -> dict[int, str]:
        """The chunks with a marker whose data is not all there: index -> what is wrong
        (``sweep.zarr/F_max/c/3: missing``). A resumed sweep computes them again.

        Each Zarr file is judged by the marker that wrote it last (two chunks of a
        structural group's edge can share one), and a file found wrong fails every
        chunk with data in it.
        """
        markers = {i: self._marker(i) for i in self.marked()}
        latest: dict[str, tuple[int, list]] = {}
        for marker in markers.values():
            sequence = int(marker.get("sequence", 0))
            for name, record in marker.get("files", {}).items():
                if name not in latest or sequence > latest[name][0]:
                    latest[name] = (sequence, record)
        wrong = {}
        for name, (_, record) in latest.items():
            problem = self._file_problem(name, record, deep)
            if problem:
                wrong[name] = problem
        found = {}
        for index, marker in markers.items():
            bad = [name for name in marker.get("files", {}) if name in wrong]
            if bad or "files" not in marker:
                found[index] = f"{ZARR}/{bad[0]}: {wrong[bad[0]]}" if bad else "no data listed"
        return found

    def _file_problem(self, name: str, record: list, deep: bool) -> str | None:
        """What is wrong with the Zarr file ``name`` (relative to the Zarr folder), written
        as ``record`` (size in bytes, sha256); None: nothing."""
        size, digest = int(record[0]), str(record[1])
        path = self.path / ZARR / name
        try:
            found = path.lstat()
        except FileNotFoundError:
            return "missing"
        except OSError as exc:
            return f"cannot be read: {exc.strerror}"
        if not stat.S_ISREG(found.st_mode):
            return "not a regular file"
        if found.st_size != size:
            return f"{found.st_size} bytes where {size} were written"
        if deep and _sha256(path) != digest:
            return "changed since it was written"
        return None

    def pending(self, plan: SweepPlan | None = None) -> list[int]:
        """The chunks a resumed sweep computes, in order: those with no marker, those whose
        data is not whole (read in full to tell), and those whose task raised (written
        failed: no member's fault, so worth another try).

        ``plan`` is checked to be this store's (SweepStoreError otherwise).
        """
        if plan is not None:
            self.check(plan)
        finished = {i for i in self.done(deep=True) if not self._marker(i).get("chunk_error")}
        return [i for i in range(self.chunking.count) if i not in finished]

    # -- writing --------------------------------------------------------------------------

    def write(self, index: int, result: ChunkResult) -> None:
        """Write chunk ``index``'s result: its region of every array, then its marker.

        The marker lists each Zarr file the region is in, with its size and
        digest as written, so that a file deleted or cut short later is found
        (:meth:`missing`). Holds nothing but ``result``. ValueError if the result
        is not that chunk's (other members, missing metrics or signals, other shapes).
        """
        import zarr

        start, stop = self.chunking.bounds(index)
        if (result.start, result.stop) != (start, stop):
            raise ValueError(
                f"chunk {index} holds members {start} to {stop - 1}, the result is of "
                f"{result.start} to {result.stop - 1}"
            )
        n = stop - start
        if len(result.errors) != n:
            raise ValueError(f"chunk {index}: {len(result.errors)} errors for {n} members")
        files: dict[str, list] = {}
        # every Zarr file written, all-NaN ones too: a file that is not there is data lost
        with zarr.config.set({"array.write_empty_chunks": True}):
            root = zarr.open_group(self.path / ZARR, mode="r+", zarr_format=3)
            for name in self.plan["metrics"]:
                values = np.asarray(result.metrics[name], dtype=float)
                if values.shape != (n,):
                    raise ValueError(f"chunk {index}: metric {name} has shape {values.shape}")
                root[name][start:stop] = values
                files |= self._written(root[name], name, start, stop)
            for name, width in self.plan["keep"].items():
                rows = np.asarray(result.signals[name], dtype=float)
                wanted = (n, root[name].shape[1], width)
                if rows.shape != wanted:
                    raise ValueError(f"chunk {index}: {name} has shape {rows.shape}, not {wanted}")
                root[name][start:stop] = rows
                files |= self._written(root[name], name, start, stop)
        marker = {
            "index": index,
            "start": start,
            "stop": stop,
            "errors": {str(start + i): e for i, e in enumerate(result.errors) if e},
            "seconds": result.seconds,
            "cpu_seconds": result.cpu_seconds,
            "engine": result.engine,
            "runs": result.runs,
            "chunk_error": getattr(result, "chunk_error", None),
            "sequence": self._next_sequence(),
            "files": files,
        }
        _write_atomic(self.path / MARKERS / f"{index:06d}.json", json.dumps(marker).encode())

    def _written(self, array: Any, name: str, start: int, stop: int) -> dict[str, list]:
        """The Zarr files of members ``start`` .. ``stop - 1`` of ``array``: name -> [size,
        sha256]."""
        step = array.chunks[0]
        found = {}
        for i in range(start // step, (stop - 1) // step + 1):
            key = array.metadata.encode_chunk_key((i,) + (0,) * (array.ndim - 1))
            relative = f"{name}/{key}"
            path = self.path / ZARR / relative
            found[relative] = [path.stat().st_size, _sha256(path)]
        return found

    def _next_sequence(self) -> int:
        """A number greater than every marker's (which chunk wrote a shared file last)."""
        if self._sequence is None:
            self._sequence = max(
                (int(self._marker(i).get("sequence", 0)) for i in self.marked()), default=0
            )
        self._sequence += 1
        return self._sequence

    # -- reading --------------------------------------------------------------------------

    def errors(self) -> dict[int, str]:
        """The error of each failed member (by member index) of the chunks done."""
        found: dict[int, str] = {}
        for index in self.done():
            found.update({int(k): v for k, v in self._marker(index)["errors"].items()})
        return found

    def _marker(self, index: int) -> dict[str, Any]:
        return json.loads((self.path / MARKERS / f"{index:06d}.json").read_text(encoding="utf-8"))

    def dataset(self, chunks: Any = None) -> xr.Dataset:
        """The results as an xarray Dataset along ``member`` (lazy: read when asked for).

        ``chunks`` goes to ``xarray.open_zarr``: None (default) reads with
        xarray's own lazy arrays, no dask; ``{}`` gives dask arrays in the
        store's chunks (for computations larger than memory).

        Coordinates: ``member`` and each swept parameter along it (and ``t``, s,
        for kept signals). Variables: each metric (NaN where the member failed
        or its chunk is not done), each kept signal (member x t x width),
        ``error`` (the member's error text, "" where it ran to the end) and
        ``done`` (whether its chunk is written). Attributes: the sweep's
        fingerprint, diagram, duration, dimensions (for :func:`to_grid`) and metrics.
        """
        import xarray as xr

        ds = xr.open_zarr(self.path / ZARR, consolidated=False, chunks=chunks)
        members = int(self.plan["members"])
        grid = [name for name, _ in self.plan["dimensions"] if name != "sample"]
        ds = ds.set_coords([*grid, *self.plan["sampled"]])
        error = np.full(members, "", dtype=object)
        done = np.zeros(members, dtype=bool)
        missing = self.missing()
        for index in self.marked():
            start, stop = self.chunking.bounds(index)
            if index in missing:
                error[start:stop] = (
                    f"chunk {index}: its data is not all there ({missing[index]}): "
                    "resume the sweep (--resume) to compute it again"
                )
                continue
            done[start:stop] = True
            for k, v in self._marker(index)["errors"].items():
                error[int(k)] = v
        ds["error"] = ("member", error.astype(str))
        ds["done"] = ("member", done)
        ds.attrs["dimensions"] = self.plan["dimensions"]
        ds.attrs["sampled"] = self.plan["sampled"]
        ds.attrs["missing_chunks"] = sorted(missing)
        return ds


def to_grid(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` (of :meth:`SweepStore.dataset`) with ``member`` reshaped to the sweep's dimensions.

    The dimensions are the grid parameters (coordinates: their values) and
    ``sample`` (0 .. n - 1; the sampled parameters are coordinates along it),
    in the sweep's order; e.g. a metric over ``ke`` x ``m2`` x ``sample``, ready
    for ``grid.F_max.mean("sample").plot()``. Variables backed by dask stay
    lazy; others are read (select the variables first: ``to_grid(ds[["F_max"]])``).
    """
    import xarray as xr

    dimensions = [(str(n), int(s)) for n, s in ds.attrs["dimensions"]]
    names = [n for n, _ in dimensions]
    sizes = [s for _, s in dimensions]
    coords: dict[str, Any] = {}
    for axis, (name, size) in enumerate(dimensions):
        if name == "sample":
            coords[name] = ("sample", np.arange(size))
            continue
        stride = math.prod(sizes[axis + 1 :])
        coords[name] = (name, np.asarray(ds[name].values[: size * stride : stride]))
    for name in ds.attrs.get("sampled", []):
        coords[name] = ("sample", np.asarray(ds[name].values[: sizes[-1]]))
    for name, coord in ds.coords.items():
        if "member" not in coord.dims and name not in coords:
            coords[name] = coord
    data_vars = {}
    for name, var in ds.data_vars.items():
        if var.dims[:1] == ("member",):
            data = (var.data if var.chunks else var.values).reshape((*sizes, *var.shape[1:]))
            data_vars[name] = xr.Variable((*names, *var.dims[1:]), data, attrs=var.attrs)
        else:
            data_vars[name] = var.variable
    return xr.Dataset(data_vars, coords=coords, attrs=dict(ds.attrs))


def _coordinates(root: Any, plan: SweepPlan, chunk: int) -> None:
    """The ``member`` index and each swept parameter's value per member, written a block
    of members at a time (made from the dimensions: memory bounded for any member count)."""
    block = max(chunk, COORDINATE_BLOCK // chunk * chunk)
    members = plan.members
    names = [*plan.values_between(0, min(1, members))]
    arrays = {
        name: root.create_array(
            name,
            shape=(members,),
            dtype="int64" if name == "member" else "float64",
            chunks=(block,),
            dimension_names=("member",),
        )
        for name in ["member", *names]
    }
    for start in range(0, members, block):
        stop = min(start + block, members)
        arrays["member"][start:stop] = np.arange(start, stop, dtype=np.int64)
        for name, values in plan.values_between(start, stop).items():
            arrays[name][start:stop] = values


def _array(
    root: Any, name: str, values: np.ndarray, dims: tuple, chunks: tuple, attrs=None
) -> None:
    array = root.create_array(
        name, shape=values.shape, dtype=values.dtype, chunks=chunks, dimension_names=dims
    )
    array[...] = values
    if attrs:
        array.attrs.update(attrs)


def _empty(root: Any, name: str, shape: tuple, dims: tuple, chunks: tuple) -> None:
    root.create_array(
        name, shape=shape, dtype="float64", chunks=chunks, fill_value=np.nan, dimension_names=dims
    )


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()


def _write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` as ``path`` whole or not at all (a temporary file renamed over it)."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def remove(out: str | os.PathLike[str]) -> None:
    """Delete the sweep store in ``out`` (SweepStoreError if ``out`` holds no store)."""
    path = Path(out)
    if not (path / PLAN_FILE).exists() or not (path / ZARR).is_dir():
        raise SweepStoreError(f"{path} holds no sweep store: not removed")
    shutil.rmtree(path)
