"""Unpacking an FMU archive safely, into a temporary folder that is always removed.

An FMU is a zip file from wherever the user got it. Before anything is written,
every member is checked: no absolute path, no ``..`` component, no drive letter
or backslash trickery, no symbolic link or other special file, at most
:data:`MAX_FILES` members and :data:`MAX_BYTES` uncompressed bytes in all (the
sizes the zip declares, and the sizes actually written, so that a lying header
cannot fill the disk). The member count is checked on the zip's central
directory before :mod:`zipfile` reads it (it builds an object per member: a
million members took 10 s and 614 MB before the refusal): the end record's
count and the directory's size first, then the directory's record headers are
counted, the same bytes zipfile would parse, stopping past :data:`MAX_FILES`.

Nothing here loads or runs code from the FMU: :func:`check_archive` and
:func:`binary_member` read the zip's directory, :func:`extract_safely` writes
files. The folders are made by :mod:`fmu.scratch`.
"""

from __future__ import annotations

import stat
import zipfile
from pathlib import Path, PurePosixPath

from blocks.engine.zip_directory import ZipDirectoryError, count_entries
from fmu.errors import FMUFileError
from fmu.scratch import new_folder, remove_folder

__all__ = ["binary_member", "check_archive", "extract_safely", "remove_folder"]

#: Most members an FMU archive may hold.
MAX_FILES = 10_000
#: Most uncompressed bytes an FMU archive may hold (1 GiB).
MAX_BYTES = 1 << 30
#: Most bytes the zip's central directory may take (16 MiB: MAX_FILES members with 1.6 kB
#: of name and fields each; a real FMU's entries take about 100 bytes).
MAX_DIRECTORY_BYTES = 16 << 20
_CHUNK = 1 << 20


def _no_such_file(path: Path) -> str:
    """Where a missing FMU was looked for, and how one is made."""
    if path.is_absolute():
        where = " at that path"
    else:
        where = f" (the path is relative to the working directory, {Path.cwd()})"
    return f"no such file{where}; `blocks fmu export DIAGRAM BLOCK -o FILE` makes one"


def check_archive(path: str | Path, *, max_files: int = MAX_FILES, max_bytes: int = MAX_BYTES):
    """The members of the FMU zip at ``path``, after checking that it unpacks safely.

    Raises :class:`FMUFileError` naming the FMU and the offending member.
    """
    label = str(path)
    try:
        with open(path, "rb") as file:
            _count_directory(label, file, max_files)
        archive = zipfile.ZipFile(path)
    except FileNotFoundError as exc:
        raise FMUFileError(label, _no_such_file(Path(path))) from exc
    except IsADirectoryError as exc:
        raise FMUFileError(label, "is a folder; give the .fmu file") from exc
    except (zipfile.BadZipFile, OSError) as exc:
        raise FMUFileError(label, f"is not a zip archive ({exc})") from exc
    with archive:
        members = archive.infolist()
        if len(members) > max_files:
            raise FMUFileError(label, f"holds {len(members)} files, more than {max_files}")
        total = 0
        for info in members:
            _check_member(label, info)
            total += info.file_size
            if total > max_bytes:
                raise FMUFileError(
                    label, f"unpacks to more than {max_bytes} bytes; refusing to extract it"
                )
        return members


def _count_directory(label: str, file, max_files: int) -> int:
    """The number of members in the zip's central directory; FMUFileError past ``max_files``
    members or :data:`MAX_DIRECTORY_BYTES` of directory (counted by
    :func:`blocks.engine.zip_directory.count_entries`, within those caps)."""
    try:
        return count_entries(file, max_entries=max_files, max_bytes=MAX_DIRECTORY_BYTES)
    except ZipDirectoryError as refused:
        if refused.what == "bytes":
            why = (
                f"its zip directory has {refused.found} bytes, more than {refused.cap}; "
                "refusing to read it"
            )
        elif refused.lying:
            why = f"holds more than {refused.cap} files"
        else:
            why = f"holds {refused.found} files, more than {refused.cap}"
        raise FMUFileError(label, why) from refused


def _check_member(label: str, info: zipfile.ZipInfo) -> None:
    name = info.filename
    if "\\" in name or "\x00" in name:
        raise FMUFileError(label, f"archive member {name!r} has a backslash or NUL in its path")
    pure = PurePosixPath(name)
    if pure.is_absolute() or (pure.parts and ":" in pure.parts[0]):
        raise FMUFileError(label, f"archive member {name!r} has an absolute path")
    if ".." in pure.parts:
        raise FMUFileError(label, f"archive member {name!r} points outside the FMU's folder")
    kind = stat.S_IFMT(info.external_attr >> 16) if info.create_system == 3 else 0
    if kind and kind not in (stat.S_IFREG, stat.S_IFDIR):
        kind = "a symbolic link" if kind == stat.S_IFLNK else "a special file"
        raise FMUFileError(label, f"archive member {name!r} is {kind}")


def extract_safely(path: str | Path, *, max_bytes: int = MAX_BYTES) -> Path:
    """Unpack the FMU at ``path`` into a new temporary folder and return it.

    The caller owns the folder (remove it with :func:`remove_folder`); on any
    error here it is removed before the error propagates.
    """
    members = check_archive(path, max_bytes=max_bytes)
    folder = new_folder()
    try:
        written = 0
        with zipfile.ZipFile(path) as archive:
            for info in members:
                target = folder.joinpath(*PurePosixPath(info.filename).parts)
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with archive.open(info) as src, open(target, "wb") as dst:
                    while chunk := src.read(_CHUNK):
                        written += len(chunk)
                        if written > max_bytes:
                            raise FMUFileError(str(path), f"unpacks to more than {max_bytes} bytes")
                        dst.write(chunk)
    except BaseException:
        remove_folder(folder)
        raise
    return folder


#: Where FMI 2.0 and FMI 3.0 put the binary of this platform (Linux x86-64), inside the FMU.
PLATFORM_FOLDERS = {"2": "binaries/linux64", "3": "binaries/x86_64-linux"}


def binary_member(members, fmi_version: str, model_identifier: str, label: str) -> str:
    """The archive path of the binary the FMU would load here; FMUFileError if it has none.

    Only the zip's directory is read: the library is neither unpacked nor loaded.
    """
    folder = PLATFORM_FOLDERS.get(fmi_version[:1])
    if folder is None:
        raise FMUFileError(label, f"FMI version {fmi_version!r} is not supported (2.0 or 3.0)")
    wanted = f"{folder}/{model_identifier}.so"
    names = {info.filename for info in members}
    if wanted not in names:
        shipped = sorted(n for n in names if n.startswith("binaries/") and not n.endswith("/"))
        has = f"; it ships {', '.join(shipped[:6])}" if shipped else "; it ships no binary"
        raise FMUFileError(
            label, f"cannot load its binary: {wanted} is not in the archive (Linux x86-64){has}"
        )
    return wanted
