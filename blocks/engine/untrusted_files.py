"""Opening the files of a folder that anyone may have written: regular files only, within a size.

A results folder (or a folder of figures) may come from a colleague, an archive
or a web page, and its entries need not be the files they are named after: a
``results.npz`` may be a symbolic link to ``/etc/shadow``, a ``metadata.json``
may be a FIFO that blocks the reader forever, a ``diagram.yaml`` a device that
never ends. So an entry of such a folder is read only if it is a regular file
of the folder itself, of at most the size its reader allows:

- no symbolic link is followed, inside the folder or out of it (``O_NOFOLLOW``):
  a run writes none, so a link is refused, not resolved;
- only a regular file is opened: the entry is looked at first (``lstat``), so a
  device or a FIFO is never opened at all, and the file opened is checked again
  on its descriptor (``fstat``), so an entry swapped in between cannot slip
  through; the open itself never waits (``O_NONBLOCK``) nor takes a terminal;
- its size is checked against the reader's cap before a byte is read, and
  :meth:`UntrustedFolder.read` stops one byte past the cap however the file grows.

The folder itself is opened once, as its user named it (a link to a folder the
user chose is followed), and every entry is opened relative to that handle, so
that all the files read come from one folder even if the path is moved meanwhile.
The module knows nothing of what the files hold: their readers check that.
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO

from blocks.errors import BlocksError

#: How an entry is opened: read only, no link followed, no wait (a FIFO), no controlling
#: terminal, not inherited by child processes.
_READ_FLAGS = (
    os.O_RDONLY
    | getattr(os, "O_NOFOLLOW", 0)
    | getattr(os, "O_NONBLOCK", 0)
    | getattr(os, "O_NOCTTY", 0)
    | getattr(os, "O_CLOEXEC", 0)
)

#: How the folder is opened: as a folder (a file of that name is refused), not inherited.
_FOLDER_FLAGS = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0)


class UntrustedFileError(BlocksError, ValueError):
    """A file of a folder from elsewhere that is not read; the message names it and says why."""


class MissingFileError(UntrustedFileError, FileNotFoundError):
    """The folder, or a file it should hold, does not exist (also a ``FileNotFoundError``)."""


class UntrustedFolder:
    """A folder whose entries are opened only as regular files of it, within a size.

    Use it as a context manager (``with UntrustedFolder(path) as folder:``); the
    handle on the folder is closed on leaving. ``path`` names the folder in messages.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        try:
            self._fd = os.open(self.path, _FOLDER_FLAGS)
        except FileNotFoundError:
            raise MissingFileError(f"{self.path}: no such folder") from None
        except NotADirectoryError:
            raise UntrustedFileError(f"{self.path}: is not a folder") from None
        except OSError as exc:
            raise UntrustedFileError(f"{self.path}: cannot be read: {_reason(exc)}") from None

    def __enter__(self) -> UntrustedFolder:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the handle on the folder (again: nothing)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def names(self) -> list[str]:
        """The names of the folder's entries, sorted (whatever they are)."""
        try:
            return sorted(os.listdir(self._fd))
        except OSError as exc:
            raise UntrustedFileError(f"{self.path}: cannot be listed: {_reason(exc)}") from None

    def exists(self, name: str) -> bool:
        """Whether the folder has an entry ``name``, of any kind (a dangling link too)."""
        return self._entry(name) is not None

    def is_file(self, name: str) -> bool:
        """Whether ``name`` is a regular file of the folder (a link to one is not)."""
        entry = self._entry(name)
        return entry is not None and stat.S_ISREG(entry.st_mode)

    def check_files(self, names: Iterable[str]) -> None:
        """Refuse (:class:`UntrustedFileError`) the first of ``names`` that the folder has as
        anything but a regular file: a link, a folder, a device, a FIFO. Missing ones pass."""
        for name in names:
            entry = self._entry(name)
            if entry is not None:
                _check(self.path / name, entry, entry.st_size)

    def open(self, name: str, max_bytes: int) -> BinaryIO:
        """The regular file ``name`` of the folder, opened for reading, at most ``max_bytes`` long.

        Raises :class:`MissingFileError` if there is none, :class:`UntrustedFileError`
        if it is anything but a regular file of at most ``max_bytes`` bytes.
        """
        return _open_regular(name, self.path / _entry(name), max_bytes, dir_fd=self._fd)

    def read(self, name: str, max_bytes: int) -> bytes:
        """The bytes of the regular file ``name`` (see :meth:`open`); a file that grows past
        ``max_bytes`` while it is read is refused too."""
        with self.open(name, max_bytes) as f:
            return _read_capped(f, self.path / name, max_bytes)

    def _entry(self, name: str) -> os.stat_result | None:
        """What the entry ``name`` is (not what a link points to); None if there is none."""
        try:
            return os.stat(_entry(name), dir_fd=self._fd, follow_symlinks=False)
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise UntrustedFileError(
                f"{self.path / name}: cannot be read: {_reason(exc)}"
            ) from None


def read_file(
    path: str | os.PathLike[str], max_bytes: int, *, follow_symlinks: bool = False
) -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` long.

    For a file named by a path rather than found in a folder. The folders of the
    path are resolved as the system resolves them; the file itself is read only if
    it is a regular file (checked before it is opened and again on what was
    opened, as in :class:`UntrustedFolder`), not a link unless ``follow_symlinks``.
    """
    where = Path(path)
    with _open_regular(where, where, max_bytes, follow_symlinks=follow_symlinks) as f:
        return _read_capped(f, where, max_bytes)


def _open_regular(
    name: str | Path,
    where: Path,
    max_bytes: int,
    *,
    dir_fd: int | None = None,
    follow_symlinks: bool = False,
) -> BinaryIO:
    """``name`` (relative to ``dir_fd``) opened for reading if it is a regular file of at most
    ``max_bytes`` bytes; messages name it ``where``."""
    try:
        seen = os.stat(name, dir_fd=dir_fd, follow_symlinks=follow_symlinks)
    except FileNotFoundError:
        raise MissingFileError(f"{where}: no such file") from None
    except OSError as exc:
        raise UntrustedFileError(f"{where}: cannot be read: {_reason(exc)}") from None
    _check(where, seen, max_bytes)  # a device or a FIFO is refused before it is opened
    flags = _READ_FLAGS & ~getattr(os, "O_NOFOLLOW", 0) if follow_symlinks else _READ_FLAGS
    try:
        fd = os.open(name, flags, dir_fd=dir_fd)
    except FileNotFoundError:
        raise MissingFileError(f"{where}: no such file (it was removed meanwhile)") from None
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.EMLINK):  # O_NOFOLLOW met a link swapped in
            raise UntrustedFileError(f"{where}: {_KINDS[stat.S_IFLNK]}") from None
        raise UntrustedFileError(f"{where}: cannot be read: {_reason(exc)}") from None
    try:
        _check(where, os.fstat(fd), max_bytes)  # what was opened, not what was looked at
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


#: Bytes read at a time past a file's size (one that grows while it is read).
_GROWTH_CHUNK = 1 << 20


def _read_capped(f: BinaryIO, where: Path, max_bytes: int) -> bytes:
    """All of ``f``, refused if it holds more than ``max_bytes`` (a file that grew meanwhile).

    A read of n bytes takes an n-byte buffer first, so the file is read to its size
    (and one byte past it), not to the cap: reading a small file costs its size.
    """
    data = f.read(min(os.fstat(f.fileno()).st_size, max_bytes) + 1)
    while len(data) <= max_bytes:
        more = f.read(min(_GROWTH_CHUNK, max_bytes + 1 - len(data)))
        if not more:
            break
        data += more
    if len(data) > max_bytes:
        raise UntrustedFileError(
            f"{where}: grew to more than {size_text(max_bytes)} while being read"
        )
    return data


def size_text(n: int) -> str:
    """A byte count in words: ``512 bytes``, ``16 MiB``, ``4.5 GiB``."""
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} bytes"


#: What an entry that is not a regular file is, in the words of the refusal.
_KINDS = {
    stat.S_IFLNK: "is a symbolic link, which is not followed",
    stat.S_IFDIR: "is a folder, not a file",
    stat.S_IFIFO: "is a FIFO (named pipe), not a file; it is not read",
    stat.S_IFCHR: "is a device, not a file; it is not read",
    stat.S_IFBLK: "is a device, not a file; it is not read",
    stat.S_IFSOCK: "is a socket, not a file; it is not read",
}


def _check(where: Path, status: os.stat_result, max_bytes: int) -> None:
    kind = stat.S_IFMT(status.st_mode)
    if kind != stat.S_IFREG:
        raise UntrustedFileError(f"{where}: {_KINDS.get(kind, 'is not a regular file')}")
    if status.st_size > max_bytes:
        raise UntrustedFileError(
            f"{where}: is {size_text(status.st_size)}, more than the cap of {size_text(max_bytes)}"
        )


def _entry(name: str) -> str:
    """``name`` if it names an entry of the folder itself (one part, not ``.`` or ``..``)."""
    if not name or name in (".", "..") or "/" in name or "\0" in name:
        raise ValueError(f"{name!r} is not the name of an entry of a folder")
    return name


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)
