"""Results of a run: time and recorded signals as numpy arrays, saved as one folder.

Each recorded signal is named by its source ``block.port``. In a single run its
array has shape (T, width); in a run of N members, (N, T, width), so that
``results[name][i]`` is what the single run of member i gives.

A results folder holds one run: :func:`replacing` writes every file of a save
into a fresh sibling folder and swaps it in whole. Reading trusts nothing in the
files (:class:`ReadLimits`): a results folder may come from anywhere.

This module holds :class:`Results` and :func:`build_results`; the rest lives
beside it, one job a module, and is re-exported here, where callers import it:

- :mod:`blocks.engine.results_writing`: writing the files (npz, CSV, atomic writes);
- :mod:`blocks.engine.results_reading`: reading untrusted files within caps;
- :mod:`blocks.engine.results_run_files`: which files a run folder may hold;
- :mod:`blocks.engine.results_folder`: the swap into place, its locks and recovery.
"""

from __future__ import annotations

import functools
import json
import os
import platform
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from blocks.engine.results_folder import (
    _exchange,  # noqa: F401  (tests patch it here)
    recover,
    replacing,
)
from blocks.engine.results_reading import (
    DEFAULT_LIMITS,
    ReadLimits,
    ResultsFileError,
    read_metadata,
    read_npz,
    results_shape,
)
from blocks.engine.results_run_files import (
    RUN_FILES,
    ResultsFolderError,
    check_replaceable,
    is_run_file,
    link_run_files,
)
from blocks.engine.results_writing import (
    csv_text,
    same_times,
    write_atomic,
    write_csv,
    write_new,
    write_npz,
)

if TYPE_CHECKING:
    from blocks.engine.schedule import ExecutionPlan

__all__ = [
    "DEFAULT_LIMITS",
    "RUN_FILES",
    "ReadLimits",
    "Results",
    "ResultsFileError",
    "ResultsFolderError",
    "build_results",
    "check_replaceable",
    "is_run_file",
    "link_run_files",
    "package_versions",
    "read_metadata",
    "read_npz",
    "recover",
    "replacing",
    "results_shape",
    "write_atomic",
    "write_new",
]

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

    def __repr__(self) -> str:
        """A short summary: status, time span, and each signal with its shape (no values)."""
        span = (
            f"t = {self.t[0]:g} .. {self.t[-1]:g} s, {len(self.t)} rows"
            if len(self.t)
            else "no rows"
        )
        members = f", {self.members} members" if self.members else ""
        lines = [f"<Results {self.status}: {span}{members}, {len(self.signals)} signals"]
        lines += [f"  {name}: {values.shape}" for name, values in self.signals.items()]
        return "\n".join(lines) + ">"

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
            if not same_times(self.times[name], self.t):
                arrays[f"t@{name}"] = self.times[name]
        npz = write_npz(folder / "results.npz", arrays)
        meta = json.dumps(self.metadata | {"status": self.status}, indent=2, default=repr)
        return {
            "npz": npz,
            "csv": write_csv(
                folder / "results.csv", self.t, self.signals, self.times, self.members
            ),
            "metadata": write_new(folder / "metadata.json", meta.encode()),
        }

    def to_csv(self) -> str:
        """The signals on the main time base as CSV: ``t``, then ``block.port[i]`` columns.

        Member runs name columns ``block.port[member][i]``.
        """
        return csv_text(self.t, self.signals, self.times, self.members)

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


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    return dict(_package_versions())


@functools.cache
def _package_versions() -> dict[str, str]:
    """Read once per process: the installed versions do not change under a running program."""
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
        n_components = sum(recorder.widths)
        if hasattr(log, "columns"):  # the engine's RecordLog: components without a copy
            ticks, data = log.columns(members, n_components)
            lo = 0
        else:
            data = _columns(log, members, n_components)
            ticks = data[..., 0] if members is None else data[0, :, 0]
            lo = 1
        t = ticks * plan.base_step
        if first_t is None:
            first_t = t
        for signal, width in zip(recorder.signals, recorder.widths, strict=True):
            key = f"{name}.{signal}" if signal in signals else signal
            signals[key] = data[..., lo : lo + width]  # a view of the recorder's rows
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
