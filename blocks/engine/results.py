"""Results of a run: time and recorded signals as numpy arrays, saved atomically.

Each recorded signal is named by its source ``block.port``. In a single run its
array has shape (T, width); in a run of N members, (N, T, width), so that
``results[name][i]`` is what the single run of member i gives.
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import tempfile
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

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
        """Write ``results.npz``, ``results.csv`` and ``metadata.json`` into ``directory``.

        Each file is written to a temporary name and renamed, so a reader never
        sees half a file. Signals on another time base than ``t`` go into the npz
        with their own time array ``t@<signal>`` and are left out of the CSV.
        """
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {"t": self.t}
        for name, values in self.signals.items():
            arrays[name] = values
            if not _same_times(self.times[name], self.t):
                arrays[f"t@{name}"] = self.times[name]
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        paths = {
            "npz": write_atomic(out / "results.npz", buffer.getvalue()),
            "csv": write_atomic(out / "results.csv", self.to_csv().encode()),
            "metadata": write_atomic(
                out / "metadata.json",
                json.dumps(
                    self.metadata | {"status": self.status}, indent=2, default=repr
                ).encode(),
            ),
        }
        return paths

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
        for row in data:
            writer.writerow([repr(float(x)) for x in row])
        return text.getvalue()

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> Results:
        """Read results written by :meth:`save`."""
        d = Path(directory)
        with np.load(d / "results.npz") as data:
            arrays = {k: data[k] for k in data.files}
        meta_path = d / "metadata.json"
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        t = arrays.pop("t")
        times = {k[2:]: v for k, v in arrays.items() if k.startswith("t@")}
        signals = {k: v for k, v in arrays.items() if not k.startswith("t@")}
        members = meta.get("members")
        return cls(
            t=t,
            signals=signals,
            times={k: times.get(k, t) for k in signals},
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
