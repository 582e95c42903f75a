"""Which files belong to a run, and whether a folder holds nothing else and may be replaced.

A save replaces its folder whole (:mod:`blocks.engine.results_folder`), so the
old folder's files are deleted with the old run: a folder is only replaced if
every file in it is one a run writes (:func:`check_replaceable`). The files of
a run are also what :func:`link_run_files` carries over into a new save, and
what :func:`holds_results` looks for.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

from blocks.engine.results_rows import row_file_names
from blocks.errors import BlocksError


class ResultsFolderError(BlocksError, ValueError):
    """A folder that a save may not replace whole (it holds other files, or cannot be swapped)."""


#: The files of a run besides its PNG plots and rows files: what :meth:`Results.save` and
#: ``blocks run`` write.
RUN_FILES = frozenset(
    {"results.npz", "results.csv", "metadata.json", "diagram.yaml", "diagram.ssp"}
)

#: The rows files of a run whose arrays did not go into results.npz: ``time-I.npy``,
#: ``rows-I.npy`` per recorder I (:mod:`blocks.engine.results_rows`).
_ROWS_FILE = re.compile(r"(time|rows)-(0|[1-9][0-9]{0,5})\.npy")


def is_rows_file(name: str) -> bool:
    """Whether a folder entry is one of a run's rows files (``time-0.npy``, ``rows-0.npy``)."""
    return _ROWS_FILE.fullmatch(name) is not None


def holds_results(folder: Path) -> bool:
    """Whether ``folder`` has an entry for a run's arrays: results.npz, or a long run's rows
    files (of any kind: what it is, reading it says, as an untrusted file)."""
    return any(os.path.lexists(folder / name) for name in ("results.npz", row_file_names(0)[0]))


#: Files made from a run's files afterwards (``blocks report``): a save may replace them with
#: the folder, but does not carry them over, since they would describe the old run.
DERIVED_FILES = frozenset({"report.html"})


def is_run_file(name: str) -> bool:
    """Whether a folder entry is one a run writes or one made from them (:data:`DERIVED_FILES`),
    or a temporary file left by a kill while writing one (``.results.npz.XXXX.tmp``)."""
    if name in RUN_FILES or name in DERIVED_FILES or is_rows_file(name):
        return True
    if name.endswith(".png") and not name.startswith("."):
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


def _carried(name: str, plots: bool) -> bool:
    """Whether a new save of the same run carries ``name`` over (a PNG only with ``plots``)."""
    if name in RUN_FILES or is_rows_file(name):
        return True
    return plots and name.endswith(".png") and is_run_file(name)


def link_run_files(
    source: str | os.PathLike[str], staging: Path, *, plots: bool = False
) -> list[str]:
    """Hard-link the run files of ``source`` (its rows files too; its PNGs with ``plots``)
    into ``staging``; their names.

    Linked through one handle on the folder, so that all come from one run even
    if ``source`` is replaced meanwhile (then ResultsFolderError: try again).
    A run's files are never changed in place, so the links share nothing that
    will change. Where links are refused (another file system), the files are copied.
    """
    fd = os.open(source, os.O_RDONLY | os.O_DIRECTORY)
    try:
        names = sorted(n for n in os.listdir(fd) if _carried(n, plots))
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
