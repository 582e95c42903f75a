"""The temporary folders that FMUs are unpacked into: named after their owner, never left behind.

A folder is ``$TMPDIR/blocks-fmu-<pid>-<random>``, where ``<pid>`` is the id of
the process that unpacked it and removes it (when the block is closed or
collected, at interpreter exit, or, for an isolated FMU, by the parent when its
child process died). A process that was killed (a segfault, SIGKILL) cannot
clean up: the first unpacking in every process therefore removes the folders
whose owner is no longer running.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path

#: Start of the name of every folder an FMU is unpacked into.
PREFIX = "blocks-fmu-"
_NAME = re.compile(re.escape(PREFIX) + r"(?P<pid>\d+)-[^/]+$")
_swept_in: int | None = None  # the pid of the process that swept last


def new_folder() -> Path:
    """A new empty folder owned by this process; stale folders are removed first (once)."""
    sweep_once()
    return Path(tempfile.mkdtemp(prefix=f"{PREFIX}{os.getpid()}-"))


def sweep_once() -> None:
    """Remove the stale folders of dead processes, the first time this process asks."""
    global _swept_in
    if _swept_in != os.getpid():
        _swept_in = os.getpid()
        remove_stale_folders()


def owner(folder: str | os.PathLike) -> int | None:
    """The pid in an unpacked FMU folder's name, or None if the name is not one of ours."""
    m = _NAME.match(Path(folder).name)
    return int(m.group("pid")) if m else None


def is_running(pid: int) -> bool:
    """Whether a process with id ``pid`` exists (one of another user counts as running)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_folders(root: str | os.PathLike | None = None) -> list[Path]:
    """Remove the unpacked FMU folders under ``root`` (default: the temp dir) of dead owners."""
    removed = []
    base = Path(root if root is not None else tempfile.gettempdir())
    try:
        entries = list(base.iterdir())
    except OSError:
        return removed
    for entry in entries:
        pid = owner(entry)
        if pid is not None and pid != os.getpid() and not is_running(pid) and entry.is_dir():
            remove_folder(entry)
            removed.append(entry)
    return removed


def remove_folders_of(pid: int, root: str | os.PathLike | None = None) -> None:
    """Remove every unpacked FMU folder that process ``pid`` owned (it has ended)."""
    base = Path(root if root is not None else tempfile.gettempdir())
    for entry in base.glob(f"{PREFIX}{pid}-*"):
        if owner(entry) == pid:
            remove_folder(entry)


def remove_folder(folder: str | os.PathLike | None) -> None:
    """Remove an unpacked FMU's folder; quietly does nothing if it is gone already."""
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)
