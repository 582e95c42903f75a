"""Replacing a results folder whole: a staging folder beside it, swapped in at the end.

A results folder holds one run. :func:`replacing` hands out a fresh staging
folder beside it and, on a clean exit, swaps it in: in one step where the file
system can exchange two folders (``renameat2``), else by moving the old folder
aside and the new one in. A save holds its parent folder's lock shared, so
that whoever gets it exclusive may tidy what killed saves left (:func:`recover`).
"""

from __future__ import annotations

import ctypes
import errno
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from blocks.engine.results_run_files import ResultsFolderError, check_replaceable
from blocks.engine.results_writing import current_umask

try:
    import fcntl
except ImportError:  # not POSIX: saves take no locks and sweep nothing
    fcntl = None  # type: ignore[assignment]

#: Names of a save's staging folder and of an old run moved aside: ``.NAME.saving-XXXX``.
_STAGING, _ASIDE = "saving-", "old-"

#: ``renameat2`` flag that swaps two paths in one step (Linux 3.15+, ext4, xfs, btrfs, tmpfs).
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


@contextmanager
def replacing(
    folder: str | os.PathLike[str],
    on_swapped: Callable[[], None] | None = None,
    *,
    keep_failed: bool = False,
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
    after it. With ``keep_failed``, a save that fails for lack of disk or memory
    (OSError, MemoryError) does not remove what it wrote: the staging folder is
    kept beside ``folder`` as ``NAME.unsaved-XXXX`` and ResultsFolderError says so
    (for a run that streamed its rows into it: they are the run).
    """
    Path(os.path.realpath(folder)).parent.mkdir(parents=True, exist_ok=True)
    target = check_replaceable(folder)
    parent_fd = os.open(target.parent, os.O_RDONLY | os.O_DIRECTORY)
    try:
        _lock_parent_and_sweep(parent_fd, target)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.{_STAGING}", dir=target.parent))
        try:
            mode = target.stat().st_mode & 0o7777 if target.is_dir() else 0o777 & ~current_umask()
            os.chmod(staging, mode)
            try:
                yield staging
            except (OSError, MemoryError) as exc:
                if keep_failed:
                    _keep_failed(staging, exc)
                raise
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
        kept = _keep_unsaved(staging)
        raise ResultsFolderError(f"{exc}; the new run was kept in {kept}") from None


def _keep_failed(staging: Path, exc: OSError | MemoryError) -> None:
    """Keep what a failed save wrote as ``NAME.unsaved-XXXX``; ResultsFolderError names it."""
    reason = "out of memory" if isinstance(exc, MemoryError) else exc.strerror or str(exc)
    try:
        kept = _keep_unsaved(staging)
    except OSError:
        return  # not even a rename: the caller's error stands, and the folder is removed
    raise ResultsFolderError(f"{reason}; what was written is kept in {kept}") from exc


def _keep_unsaved(staging: Path) -> Path:
    """Rename a staging folder to a visible ``NAME.unsaved-XXXX`` beside it (kept, not swept)."""
    kept = staging.with_name(staging.name.lstrip(".").replace(_STAGING, "unsaved-", 1))
    os.rename(staging, kept)
    return kept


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
