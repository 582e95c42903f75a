"""The compile cache's folders and files: private to the user, or not used.

Whatever is loaded from the cache runs as the user (numba's index and machine-code
files are pickles), so the cache is a trust boundary. Its argument: a file can
only be trusted if nobody but the user (and root) could have written it. That
holds for a file when

* its folder is owned by the user and writable by nobody else (no group or other
  write bit: nobody else can add, replace or remove an entry in it),
* every folder above it is owned by the user or root and writable by nobody else,
  or sticky (like ``/tmp``: nobody else can rename or remove what is the user's),
  so that nobody can swap the folder itself; a symbolic link on the way is
  followed only when the user or root owns it, and the folders of its target are
  checked the same way,
* the file is a regular file (not a link), owned by the user and writable by
  nobody else.

:func:`private_folder` gives a folder that holds (creating the missing part of
its path 0700, one component at a time, each checked) or raises
:class:`UntrustedFolder` naming why not; files are read and written only through
the functions here, which check them. Against damage rather than malice (a file
truncated by a full disk or a crash) an entry's files are *sealed*: their SHA-256
digests are kept in a seal file beside the entry, written after they were, and
files that do not match their seal are removed unread (:func:`sealed`).

The module knows nothing of what the entries hold; an entry is a name, its
files, and its seal.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import stat
import tempfile
import warnings
from collections.abc import Iterable
from pathlib import Path

#: Largest cache file read (bytes); a bigger one is not an entry of ours.
MAX_FILE_BYTES = 256 * 2**20

#: The file names of entries: ``<kind>_<32 hex digits>.…``, and temporaries of them.
_ENTRY_FILE = re.compile(r"^\.?[a-z][a-z0-9_]*_[0-9a-f]{32}\.")

_SYMLINK_HOPS = 40


class UntrustedFolder(Exception):
    """A folder that others could write (or that cannot be made), so nothing in it is used."""


class CompileCacheWarning(UserWarning):
    """The compile cache is not used for a run (which still runs, compiled without it)."""


def cache_folder() -> Path:
    """Where compiled programs are kept: $BLOCKS_CACHE_DIR, else the user's cache folder."""
    configured = os.environ.get("BLOCKS_CACHE_DIR")
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "blocks" / "compiled"


def warn_once(message: str) -> None:
    """Say ``message`` as a :class:`CompileCacheWarning`, once per process, on one line.

    The warning names no line of code (which Python would print as a second line):
    it concerns the user's cache folder, not a call.
    """
    if message not in _said:
        _said.add(message)
        warnings.warn_explicit(message, CompileCacheWarning, filename="blocks", lineno=0)


_said: set[str] = set()


def private_folder(path: Path, *, create: bool = True, tighten: bool = False) -> Path:
    """``path`` as a folder that only this user can write, its missing part created 0700.

    Returns the real folder (symbolic links resolved). Raises :class:`UntrustedFolder`
    (naming the folder and why) when it, or a folder above it, could be written by
    another user, or when it cannot be created. With ``tighten``, a folder of the
    user's at ``path`` itself (not a link) is made 0700 first: for folders whose
    files are all checked against a seal (see :func:`sealed`), so that what others
    could have put there while it was open is never used.
    """
    path = Path(os.path.abspath(path))
    reason, existing, missing = _walk(path)
    if reason is None and missing:
        if not create:
            raise UntrustedFolder(f"{path} does not exist")
        reason = _make(existing, missing)
        if reason is None:
            reason, existing, missing = _walk(path)
    elif tighten and _made_private(path):
        reason, existing, missing = _walk(path)
    if reason is not None:
        raise UntrustedFolder(reason)
    return existing


def _made_private(path: Path) -> bool:
    """Make the user's own folder ``path`` (not a link) 0700; whether its mode changed."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    except OSError:
        return False
    try:
        info = os.fstat(fd)
        if info.st_uid != _uid() or not info.st_mode & 0o077:
            return False
        os.fchmod(fd, 0o700)
        return True
    finally:
        os.close(fd)


def _uid() -> int:
    """This process's effective user id (-1 where the system has none: nothing is trusted)."""
    return os.geteuid() if hasattr(os, "geteuid") else -1


def _walk(path: Path) -> tuple[str | None, Path, list[str]]:
    """Follow ``path`` from ``/``: (why it is not private or None, the real folder reached, the
    names still missing below it)."""
    uid = _uid()
    pending = list(reversed(path.parts[1:]))
    current = Path(path.parts[0])
    hops = 0
    reason = _above_problem(current, os.lstat(current), uid)
    while pending and reason is None:
        name = pending.pop()
        if name in ("", "."):
            continue
        if name == "..":
            current = current.parent
            continue
        candidate = current / name
        try:
            info = os.lstat(candidate)
        except FileNotFoundError:
            missing = [name, *reversed(pending)]
            if ".." in missing:
                return f"{path} cannot be made (it goes up from a missing folder)", current, []
            return None, current, [n for n in missing if n not in ("", ".")]
        except OSError as error:
            return f"{candidate} cannot be read ({error.strerror})", current, []
        if stat.S_ISLNK(info.st_mode):
            hops += 1
            if info.st_uid not in (uid, 0):
                return f"{candidate} is a symbolic link owned by another user", current, []
            if hops > _SYMLINK_HOPS:
                return f"{path} has too many symbolic links", current, []
            target = Path(os.readlink(candidate))
            if target.is_absolute():
                current = Path(target.parts[0])
                pending.extend(reversed(target.parts[1:]))
            else:
                pending.extend(reversed(target.parts))
            continue
        if not stat.S_ISDIR(info.st_mode):
            return f"{candidate} is not a folder", current, []
        if pending:  # the last folder is checked as the cache folder itself, below
            reason = _above_problem(candidate, info, uid)
        current = candidate
    if reason is None:
        reason = _own_problem(current, os.lstat(current), uid)
    return reason, current, []


def _above_problem(folder: Path, info: os.stat_result, uid: int) -> str | None:
    """Why ``folder``, on the way to the cache, would let another user swap what is below it."""
    if info.st_uid not in (uid, 0):
        return f"{folder} is owned by another user (uid {info.st_uid})"
    if info.st_mode & 0o022 and not info.st_mode & stat.S_ISVTX:
        return f"{folder} can be written by others and is not sticky (mode {_mode(info)})"
    return None


def _own_problem(folder: Path, info: os.stat_result, uid: int) -> str | None:
    """Why ``folder`` itself cannot hold trusted files."""
    if info.st_uid != uid:
        return f"{folder} is owned by another user (uid {info.st_uid})"
    if info.st_mode & 0o022:
        return f"{folder} can be written by its group or by others (mode {_mode(info)})"
    return None


def _mode(info: os.stat_result) -> str:
    return oct(stat.S_IMODE(info.st_mode))


def _make(existing: Path, missing: list[str]) -> str | None:
    """Create ``missing`` below ``existing``, 0700, one component at a time; why not, or None."""
    folder = existing
    for name in missing:
        folder = folder / name
        try:
            os.mkdir(folder, 0o700)
        except FileExistsError:
            pass  # made meanwhile (by whom is checked by the walk that follows)
        except OSError as error:
            return f"{folder} cannot be created ({error.strerror})"
    return None


def read_text(folder: Path, name: str) -> str | None:
    """The text of the trusted file ``folder/name``, or None (missing, untrusted, not text)."""
    data = read_bytes(folder / name)
    if data is None:
        return None
    try:
        return data.decode()
    except UnicodeDecodeError:
        return None


def read_bytes(path: Path, *, make_private: bool = False) -> bytes | None:
    """The bytes of ``path`` if it is a regular file of the user's that only the user can
    write (opened without following a link, never blocking on a FIFO), else None.

    With ``make_private``, a file of the user's that others may write is made 0600
    first (for files just written into a 0700 folder, under the umask).
    """
    flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        return None
    try:
        info = os.fstat(fd)
        if make_private and stat.S_ISREG(info.st_mode) and info.st_uid == _uid():
            os.fchmod(fd, stat.S_IMODE(info.st_mode) & 0o700)
            info = os.fstat(fd)
        if not trusted_file(info) or info.st_size > MAX_FILE_BYTES:
            return None
        with os.fdopen(os.dup(fd), "rb") as file:
            # As much as the file holds (read(n) allocates n bytes first), then, should it have
            # grown since, on as far as the limit.
            data = file.read(info.st_size + 1)
            if len(data) > info.st_size:
                data += file.read(MAX_FILE_BYTES + 1 - len(data))
            return data
    except OSError:
        return None
    finally:
        os.close(fd)


def trusted_file(info: os.stat_result) -> bool:
    """Whether ``info`` (an lstat or fstat) is a regular file only this user can have written."""
    return stat.S_ISREG(info.st_mode) and info.st_uid == _uid() and not info.st_mode & 0o022


def write_text(folder: Path, name: str, text: str) -> None:
    """Write ``folder/name`` atomically (a 0600 temporary renamed over it); OSError if not."""
    fd, temporary = tempfile.mkstemp(prefix=f".{name}.", dir=folder)
    try:
        with os.fdopen(fd, "w") as file:
            file.write(text)
        os.replace(temporary, folder / name)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def seal(folder: Path, name: str, files: Iterable[Path]) -> None:
    """Record the digests of entry ``name``'s ``files`` (its seal, kept in ``folder``).

    Files below ``folder`` are named relative to it, so a cache folder keeps its
    entries when it is moved or copied.
    """
    digests = {}
    for path in files:
        data = read_bytes(path, make_private=True)
        if data is None:
            raise OSError(f"{path} is not a file of this user's")
        digests[_seal_key(folder, path)] = hashlib.sha256(data).hexdigest()
    write_text(folder, _seal_name(name), json.dumps({"files": digests}, indent=1))


def sealed(folder: Path, name: str, files: Iterable[Path] | None = None) -> bool:
    """Whether entry ``name``'s seal lists exactly ``files`` (any, if None) and each matches it.

    Each file is read as :func:`read_bytes` does, so a link, a file of another user's
    or one that others may write never matches.
    """
    digests = _seal(folder, name)
    if not digests:
        return False
    if files is not None and set(digests) != {_seal_key(folder, path) for path in files}:
        return False
    for key, digest in digests.items():
        data = read_bytes(folder / key)
        if data is None or hashlib.sha256(data).hexdigest() != digest:
            return False
    return True


def sealed_files(folder: Path, name: str) -> list[Path]:
    """The files that entry ``name``'s seal lists (none when it has no readable seal)."""
    return [folder / key for key in _seal(folder, name)]


def _seal(folder: Path, name: str) -> dict[str, str]:
    """The digests of entry ``name``'s seal by file, or {} when it has no readable seal."""
    text = read_text(folder, _seal_name(name))
    try:
        digests = json.loads(text)["files"] if text is not None else {}
    except (ValueError, TypeError, KeyError):
        return {}
    if not isinstance(digests, dict):
        return {}
    return {str(k): str(v) for k, v in digests.items()}


def _seal_key(folder: Path, path: Path) -> str:
    return str(path.relative_to(folder)) if path.is_relative_to(folder) else str(path)


def unseal(folder: Path, name: str, files: Iterable[Path]) -> None:
    """Remove entry ``name``'s seal and ``files`` (as far as they can be removed)."""
    for path in [folder / _seal_name(name), *files]:
        with contextlib.suppress(OSError):
            path.unlink(missing_ok=True)


def _seal_name(name: str) -> str:
    return f"{name}.seal.json"


def clear(folder: Path | None = None) -> None:
    """Remove every entry from the cache ``folder`` (default :func:`cache_folder`).

    Only files named like entries are removed, in the folder and its ``__pycache__``,
    and only in a folder that is private (see :func:`private_folder`): a folder
    that others can write is left alone.
    """
    try:
        root = private_folder(folder or cache_folder(), create=False)
    except (UntrustedFolder, OSError):
        return
    for place in (root / "__pycache__", root):
        if place.is_symlink() or not place.is_dir():
            continue
        for path in place.iterdir():
            if _ENTRY_FILE.match(path.name) and not path.is_dir():
                path.unlink(missing_ok=True)
    for place in (root / "__pycache__", root):
        with contextlib.suppress(OSError):  # not empty: it holds more than our entries
            place.rmdir()
