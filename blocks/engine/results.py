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
- :mod:`blocks.engine.results_rows`: the rows files a run streams its rows into;
- :mod:`blocks.engine.results_reading`: reading untrusted files within caps;
- :mod:`blocks.engine.untrusted_files`: opening them, as regular files of the folder only;
- :mod:`blocks.engine.results_run_files`: which files a run folder may hold;
- :mod:`blocks.engine.results_folder`: the swap into place, its locks and recovery.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.results_folder import (
    _exchange,  # noqa: F401  (tests patch it here)
    recover,
    replacing,
)
from blocks.engine.results_reading import (
    DEFAULT_LIMITS,
    MissingResultsError,
    ReadLimits,
    ResultsFileError,
    UntrustedFileError,
    read_metadata,
    read_npz,
    read_results_files,
    results_shape,
)
from blocks.engine.results_rows import (
    MANIFEST_KEY,
    StoredRows,
    read_row_files,
    row_file_names,
    write_row_files,
)
from blocks.engine.results_run_files import (
    RUN_FILES,
    ResultsFolderError,
    check_replaceable,
    holds_results,
    is_rows_file,
    is_run_file,
    link_run_files,
)
from blocks.engine.results_writing import (
    MAX_NPZ_BYTES,
    csv_text,
    csv_too_big,
    same_times,
    write_atomic,
    write_csv,
    write_csv_rows,
    write_new,
    write_npz,
    writing_atomically,
)
from blocks.engine.scoped_names import owner_and_member

if TYPE_CHECKING:
    import pandas as pd
    import xarray as xr
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from blocks.engine.schedule import ExecutionPlan

__all__ = [
    "DEFAULT_LIMITS",
    "RUN_FILES",
    "MissingResultsError",
    "ReadLimits",
    "Results",
    "ResultsFileError",
    "ResultsFolderError",
    "UntrustedFileError",
    "build_results",
    "check_replaceable",
    "holds_results",
    "is_rows_file",
    "is_run_file",
    "link_run_files",
    "package_versions",
    "read_metadata",
    "read_npz",
    "recover",
    "replacing",
    "results_shape",
    "write_atomic",
    "write_csv_rows",
    "write_new",
    "writing_atomically",
]

#: Most signals :meth:`Results.plot` draws when it is given no names (more: it asks for names).
PLOT_ALL_MAX = 8

#: The optional packages of the Python API, with what to install (the ``data`` extra has both).
_OPTIONAL = {
    "pandas": "pip install pandas  (or: pip install 'blocks[data]')",
    "xarray": "pip install xarray  (or: pip install 'blocks[data]')",
}

#: Distributions whose versions go into metadata.json.
_VERSIONED = ("blocks", "numpy", "scipy", "control", "fmpy", "PyYAML", "matplotlib")


@dataclass
class Results:
    """Recorded signals of one run.

    ``t`` (s) is the time base of the first recorder; ``times`` gives each
    signal's own time base (the same array unless recorders run at other rates).
    ``status`` is ``"completed"``, ``"interrupted"`` (Ctrl-C) or ``"failed"``.
    ``stored`` says where a run streamed its rows (then the arrays map those files).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    times: dict[str, np.ndarray]
    metadata: dict[str, Any] = field(default_factory=dict)
    status: str = "completed"
    members: int | None = None
    stored: StoredRows | None = field(default=None, repr=False, compare=False)

    @property
    def units(self) -> dict[str, str]:
        """The unit of each recorded signal whose port declares one (``{"arm.x": "m"}``)."""
        found = self.metadata.get("units")
        if not isinstance(found, Mapping):
            return {}
        return {k: v for k, v in found.items() if isinstance(k, str) and isinstance(v, str)}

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

    # -- pandas, xarray, matplotlib ------------------------------------------------------------

    def to_pandas(self) -> pd.DataFrame:
        """The signals on the main time base as a pandas DataFrame, one column per component.

        Columns are named ``block.port[i]`` (component ``i``, also for a width-1
        signal), in the order the signals were recorded; values are the arrays of
        ``results[name]`` unchanged (float64). A single run is indexed by ``t``
        (s). A members run is in long form, the layout ``groupby`` expects: a
        MultiIndex ``(member, t)``, member 0's rows first, so that
        ``df.xs(i, level="member")`` is what member i alone gives and
        ``df.groupby(level="t").mean()`` is the mean over members.

        Signals recorded on another time base than ``t`` cannot share the index:
        they are left out with a warning (read them from ``results.times[name]``
        and ``results[name]``, or use :meth:`to_xarray`, which keeps them).

        pandas is not a dependency of blocks: ImportError says how to install it.
        """
        pd = _optional("pandas")
        names = [n for n in self.signals if same_times(self.times[n], self.t)]
        _warn_left_out([n for n in self.signals if n not in names])
        columns: dict[str, np.ndarray] = {}
        for name in names:
            values = self.signals[name]
            for i in range(values.shape[-1]):
                columns[f"{name}[{i}]"] = values[..., i].reshape(-1)
        if self.members is None:
            index = pd.Index(self.t, name="t")
        else:
            index = pd.MultiIndex.from_product([range(self.members), self.t], names=["member", "t"])
        return pd.DataFrame(columns, index=index)

    def to_xarray(self) -> xr.Dataset:
        """The run as an xarray Dataset: one variable per signal, time in s, metadata as attrs.

        Variable ``block.port`` has dims ``("t", "block.port_dim")``, or
        ``("member", "t", "block.port_dim")`` for a members run (coordinate
        ``member`` = 0, 1, ...). Coordinate ``t`` carries ``units = "s"``; a
        signal on another time base gets its own time dim and coordinate
        ``t@block.port`` (as in the npz), so every signal is kept. The Dataset's
        attrs are the JSON-simple entries of ``metadata`` (texts and numbers, e.g.
        ``diagram``, ``engine``, ``base_step``; booleans as 0/1, as netCDF stores
        them) and ``status``; nested entries (``versions``) and nulls are left out.

        xarray is not a dependency of blocks: ImportError says how to install it.
        """
        xr = _optional("xarray")
        coords: dict[str, Any] = {"t": ("t", self.t, {"units": "s", "long_name": "time"})}
        if self.members is not None:
            coords["member"] = ("member", np.arange(self.members))
        data_vars: dict[str, Any] = {}
        for name, values in self.signals.items():
            t_dim = "t"
            if not same_times(self.times[name], self.t):
                t_dim = f"t@{name}"
                coords[t_dim] = (t_dim, self.times[name], {"units": "s", "long_name": "time"})
            dims = (t_dim, f"{name}_dim")
            unit = {"units": self.units[name]} if name in self.units else {}
            data_vars[name] = (dims if self.members is None else ("member", *dims), values, unit)
        attrs: dict[str, str | int | float] = {}
        for key, value in self.metadata.items():
            if isinstance(value, bool):
                attrs[key] = int(value)
            elif isinstance(value, str | int | float):
                attrs[key] = value
        attrs["status"] = self.status
        return xr.Dataset(data_vars, coords=coords, attrs=attrs)

    def plot(
        self,
        *signals: str,
        ax: Axes | None = None,
        units: Mapping[str, str] | None = None,
        title: str | None = None,
    ) -> Figure | Axes:
        """Draw ``signals`` (names ``block.port``) against time, one line per component.

        With no names, every signal is drawn if there are at most
        :data:`PLOT_ALL_MAX` of them (else ValueError: name the ones to draw). A
        members run draws each member's line. The x label is ``time (s)``; the y
        label names the signals with their units, taken from ``units`` (``{name:
        unit}``) else from the ports' units the run recorded (:attr:`units`). A
        run that did not complete says so in the title. The drawing is
        :mod:`blocks.plotting`'s, as for the PNGs of ``blocks run``.

        Without ``ax`` a new matplotlib Figure is made (no pyplot, no display:
        works headless; show it in Jupyter or ``fig.savefig(path)``) and returned;
        with ``ax`` the lines go onto it and it is returned.
        """
        from blocks.plotting import _draw_axes  # plotting imports this module

        names = list(signals) or list(self.signals)
        if not signals and len(names) > PLOT_ALL_MAX:
            raise ValueError(
                f"{len(names)} signals are recorded, more than {PLOT_ALL_MAX} to draw at once: "
                f"name the ones to plot, e.g. results.plot({names[0]!r})"
            )
        from blocks.plotting import units_label

        known = dict(units) if units is not None else self.units
        heading = title or ""
        if self.status != "completed":
            heading = f"{heading} (run {self.status})".strip()
        spec = {
            "signals": [{"name": n} for n in names],
            "ylabel": units_label(names, known),
            "title": heading,
        }
        if ax is not None:
            _draw_axes(ax, self, spec)
            return ax
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        figure = Figure(figsize=(8.0, 4.0), layout="constrained")
        FigureCanvasAgg(figure)
        _draw_axes(figure.subplots(), self, spec)
        return figure

    # -- files --------------------------------------------------------------------------------

    def save(self, directory: str | os.PathLike[str]) -> dict[str, Path]:
        """Write the run's files (see :meth:`write_into`) as ``directory``.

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

    def write_into(self, folder: Path, notes: list[str] | None = None) -> dict[str, Path]:
        """Write the result files into ``folder`` (a staging folder of :func:`replacing`).

        The arrays go to ``results.npz`` if they take at most
        :data:`~blocks.engine.results_writing.MAX_NPZ_BYTES`, else to rows files
        (:mod:`~blocks.engine.results_rows`; those a run streamed into ``folder``
        stay as they are). ``results.csv`` is written where it cannot exceed
        :data:`~blocks.engine.results_writing.MAX_CSV_BYTES`; ``metadata.json``
        last, with a one-line note (``save_notes``) on each file left out. With
        ``notes`` (a list, where the notes are added), a results.npz or
        results.csv that the disk or the memory cannot take is left out with its
        note, the rows files kept; without, that raises.
        """
        found: list[str] = []
        written, layout = self._write_arrays(folder, found if notes is not None else None)
        too_big = csv_too_big(self.t, self.signals, self.times)
        if too_big is not None:
            found.append(too_big)
        else:
            try:
                written["csv"] = write_csv(
                    folder / "results.csv", self.t, self.signals, self.times, self.members
                )
            except (OSError, MemoryError) as exc:
                if notes is None:
                    raise
                (folder / "results.csv").unlink(missing_ok=True)
                found.append(f"results.csv not written: {_reason(exc)}")
        meta = {k: v for k, v in self.metadata.items() if k not in (MANIFEST_KEY, "save_notes")}
        meta |= layout | ({"save_notes": found} if found else {}) | {"status": self.status}
        text = json.dumps(meta, indent=2, default=repr)
        written["metadata"] = write_new(folder / "metadata.json", text.encode())
        if notes is not None:
            notes.extend(found)
        return written

    def _write_arrays(
        self, folder: Path, notes: list[str] | None
    ) -> tuple[dict[str, Path], dict[str, Any]]:
        """Write the arrays as results.npz or rows files; the files and metadata entries."""
        stored = self.stored
        if stored is not None and os.path.realpath(stored.folder) != os.path.realpath(folder):
            stored = None  # rows streamed elsewhere: written here from their maps
        other_times = sum(v.nbytes for k, v in self.times.items() if v is not self.t)
        size = self.t.nbytes + sum(v.nbytes for v in self.signals.values()) + other_times
        if size <= MAX_NPZ_BYTES:
            try:
                npz = write_npz(folder / "results.npz", self._npz_arrays())
            except (OSError, MemoryError) as exc:
                if notes is None or stored is None:
                    raise
                (folder / "results.npz").unlink(missing_ok=True)
                notes.append(f"results.npz not written ({_reason(exc)}): the rows files hold it")
            else:
                if stored is not None:
                    for name in _row_files(stored.manifest):
                        (folder / name).unlink()
                return {"npz": npz}, {}
        if stored is not None:
            manifest = stored.manifest
        else:
            manifest = write_row_files(folder, self.t, self.signals, self.times, self.members)
        files = {name.removesuffix(".npy"): folder / name for name in _row_files(manifest)}
        return files, {MANIFEST_KEY: manifest}

    def _npz_arrays(self) -> dict[str, np.ndarray]:
        """``t``, every signal, and ``t@NAME`` for a signal on another time base."""
        arrays: dict[str, np.ndarray] = {"t": self.t}
        for name, values in self.signals.items():
            arrays[name] = values
            if not same_times(self.times[name], self.t):
                arrays[f"t@{name}"] = self.times[name]
        return arrays

    def to_csv(self) -> str:
        """The signals on the main time base as CSV: ``t``, then ``block.port[i]`` columns.

        Member runs name columns ``block.port[member][i]``.
        """
        return csv_text(self.t, self.signals, self.times, self.members)

    @classmethod
    def load(cls, directory: str | os.PathLike[str], limits: ReadLimits | None = None) -> Results:
        """Read results written by :meth:`save` or ``blocks run``, trusting nothing in the files.

        Only regular files of the folder are read (no symbolic link is followed, no
        device or FIFO opened), each within its cap. The npz is read member by
        member after its zip directory and headers are checked against ``limits``
        (nothing is inflated beyond them, nothing is unpickled); the rows files of a
        long run are memory-mapped after their headers are checked. The arrays and
        metadata are checked to have the shapes a run writes. Anything else raises
        :class:`ResultsFileError` naming the file; a missing folder or results.npz,
        :class:`MissingResultsError` (a ResultsFileError and a ``FileNotFoundError``).
        """
        limits = limits or DEFAULT_LIMITS
        d = Path(directory)
        arrays, meta = read_results_files(d, limits, read_row_files)
        t, signals, times, members = results_shape(arrays, meta, d)
        return cls(
            t=t,
            signals=signals,
            times=times,
            metadata=meta,
            status=meta.get("status", "completed"),
            members=members,
        )


def _row_files(manifest: list) -> list[str]:
    """The names of the rows files a ``row_files`` entry describes."""
    return [name for index in range(len(manifest)) for name in row_file_names(index)]


def _reason(exc: BaseException) -> str:
    """Why a file could not be written, in a few words (``No space left on device``)."""
    if isinstance(exc, MemoryError):
        return "out of memory"
    return getattr(exc, "strerror", None) or str(exc) or type(exc).__name__


def _optional(module: str) -> Any:
    """Import ``module`` (pandas or xarray, not dependencies of blocks) or say how to install it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"Results.to_{module}() needs {module}, which is not installed: {_OPTIONAL[module]}"
        ) from exc


def _warn_left_out(names: list[str]) -> None:
    """Warn that ``names`` (on another time base than ``t``) are not in the DataFrame."""
    if names:
        warnings.warn(
            f"left out of the DataFrame, recorded on another time base than t: "
            f"{', '.join(names)} (to_xarray() keeps them)",
            stacklevel=3,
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
    diagram_sha256: str | None = None,
    stored_in: Path | None = None,
) -> Results:
    """Assemble the recorders' logs into :class:`Results` with their metadata.

    ``diagram_sha256`` is the diagram's fingerprint when the caller keeps it (a
    simulator computes it once, not at every run); else it is computed here.
    ``stored_in`` is the folder the logs streamed their rows into, if they did.
    """
    members = plan.backend.members
    signals: dict[str, np.ndarray] = {}
    times: dict[str, np.ndarray] = {}
    first_t: np.ndarray | None = None
    manifest: list[list[list[str | int]]] = []
    for name in plan.recorders:
        recorder = plan.diagram.blocks[name]
        log = logs.get(name, [])
        n_components = sum(recorder.widths)
        if hasattr(log, "columns"):  # the engine's RecordLog: times and components, no copy
            t, data = log.columns(members, n_components)
            lo = 0
        else:
            data = _columns(log, members, n_components)
            t = (data[..., 0] if members is None else data[0, :, 0]) * plan.base_step
            lo = 1
        if first_t is None:
            first_t = t
        manifest.append([])
        for signal, width in zip(recorder.signals, recorder.widths, strict=True):
            key = f"{name}.{signal}" if signal in signals else signal
            signals[key] = data[..., lo : lo + width]  # a view of the recorder's rows
            times[key] = t
            manifest[-1].append([key, width])
            lo += width
    units = {}
    for name in plan.recorders:
        recorder = plan.diagram.blocks[name]
        for signal, port in zip(recorder.signals, recorder.input_ports, strict=True):
            unit = signal_unit(plan.diagram, signal, Endpoint(name, port.name))
            if unit:
                units[signal] = unit
    meta = {
        "diagram": plan.diagram.name,
        "diagram_sha256": diagram_sha256 or plan.diagram.fingerprint(),
        "base_step": plan.base_step,
        "duration": duration,
        "members": members,
        "wall_time_s": wall_time,
        "versions": package_versions(),
        "error": error,
        "units": units,
    } | metadata
    return Results(
        t=first_t if first_t is not None else np.zeros(0),
        signals=signals,
        times=times,
        metadata=meta,
        status=status,
        members=members,
        stored=StoredRows(Path(stored_in), manifest) if stored_in is not None else None,
    )


def signal_unit(diagram: Diagram, signal: str, recorded_at: Endpoint) -> str:
    """The unit of the recorded ``signal``: its port's, as the name says it (a subsystem's
    output ``controller.Fa`` has the unit its interface declares), else the unit of the
    port that drives the recorder's input ``recorded_at``."""
    from blocks.engine.subsystem import find_block  # it builds on the diagram's module

    owner, port = owner_and_member(signal)
    named = find_block(diagram, owner) if owner else None
    if named is not None and any(p.name == port for p in named.output_ports):
        return named.output_port(port).unit
    source = diagram.driver(recorded_at)
    return diagram.blocks[source.block].output_port(source.port).unit if source else ""
