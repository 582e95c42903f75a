"""Opening an ``.ssp`` safely: the zip checked by :mod:`fmu.archive`, members read with a bound.

An SSP is a zip from wherever the user got it (SSP 1.0, 3). Before anything is
read, :func:`fmu.archive.check_archive` checks every member (no absolute
path, no ``..``, no symbolic link or special file, at most :data:`MAX_FILES`
members and :data:`MAX_BYTES` bytes); unpacking goes through
:func:`fmu.archive.extract_safely`, which checks the sizes actually written too.
Nothing here runs code from the package.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

from fmu.archive import check_archive, extract_safely, remove_folder
from fmu.errors import FMUFileError
from fmu.ssp.errors import SSPFileError, fail
from fmu.ssp.namespaces import DEFAULT_SSD

__all__ = ["MAX_BYTES", "MAX_FILES", "Package", "open_package", "remove_folder", "unpack"]

#: Most members an SSP archive may hold.
MAX_FILES = 10_000
#: Most uncompressed bytes an SSP archive may hold, its FMUs included (2 GiB).
MAX_BYTES = 2 << 30
_PACKAGING = "3 System Structure Package"


@dataclass(frozen=True)
class Package:
    """An SSP archive whose members were checked: its path, its label in messages, its files."""

    path: Path
    label: str
    files: frozenset[str]

    def where(self, member: str, line: int | None = None) -> str:
        """``file.ssp:member[:line]``, the location of a mistake in a member."""
        return f"{self.label}:{member}" + (f":{line}" if line else "")

    def read(self, member: str, limit: int) -> bytes:
        """The bytes of ``member``, at most ``limit`` of them (SSPFileError beyond)."""
        with zipfile.ZipFile(self.path) as archive, archive.open(member) as f:
            data = f.read(limit + 1)
        if len(data) > limit:
            raise fail(self.where(member), f"is more than {limit} bytes; refusing to read it")
        return data


def open_package(path: str | Path) -> Package:
    """The checked :class:`Package` at ``path``; SSPFileError saying why it cannot be opened."""
    file = Path(path)
    label = str(path)
    if file.is_dir():
        raise fail(label, "is a folder; give the .ssp file")
    if not file.is_file():
        raise fail(label, "no such file; `blocks ssp export DIAGRAM -o FILE` makes one")
    if not zipfile.is_zipfile(file):
        raise fail(label, "is not a zip archive; an SSP must be one", _PACKAGING)
    try:
        members = check_archive(file, max_files=MAX_FILES, max_bytes=MAX_BYTES)
    except FMUFileError as exc:
        raise _as_package_error(exc, label) from exc
    files = frozenset(info.filename for info in members if not info.is_dir())
    if DEFAULT_SSD not in files:
        raise fail(label, f"has no {DEFAULT_SSD} at its root", _PACKAGING)
    return Package(file, label, files)


def unpack(package: Package) -> Path:
    """Unpack ``package`` into a new temporary folder the caller owns (remove_folder removes it)."""
    try:
        return extract_safely(package.path, max_bytes=MAX_BYTES)
    except FMUFileError as exc:
        raise _as_package_error(exc, package.label) from exc


def _as_package_error(exc: FMUFileError, label: str) -> SSPFileError:
    """The archive check's message, said of the package rather than of an FMU."""
    message = exc.message.removeprefix(f"FMU {exc.fmu}: ").replace(
        "the FMU's folder", "the package"
    )
    return fail(label, message, _PACKAGING)
