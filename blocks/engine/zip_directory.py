"""How many entries a zip lists, found within caps before :mod:`zipfile` reads its directory.

``zipfile.ZipFile`` makes an object for every record of the zip's central
directory before anyone can look at the count: a zip of a million tiny entries
costs hundreds of MB and seconds to open, only to be refused. So the directory
is measured first: its size and declared count come from the end record (read by
zipfile's own reader, so that both look at the same directory), and its records
are then counted in the directory's bytes (a count that lies is not believed:
zipfile reads records until the directory's size is used up, whatever the count
says). Work and memory are bounded by the caps, whatever the archive declares.
"""

from __future__ import annotations

import struct
import zipfile
from typing import BinaryIO

#: A central directory record: its signature, then the lengths of its name, extra field and
#: comment (46 bytes in all before them).
_RECORD = struct.Struct("<4s24xHHH12x")
_RECORD_SIGNATURE = b"PK\x01\x02"
#: zip64's end record and its locator, which lie between the directory and the end record.
_ZIP64_TRAILER = 56 + 20


class ZipDirectoryError(ValueError):
    """A zip's directory over a cap: ``what`` is ``"entries"`` or ``"bytes"``, ``found`` how
    many it declares, ``cap`` the cap; ``lying`` if it declares fewer entries than it holds
    (then ``found`` is the count declared, and more than ``cap`` were counted)."""

    def __init__(self, what: str, found: int, cap: int, *, lying: bool = False) -> None:
        said = (
            f"declares {found} {what} but lists more than {cap}"
            if lying
            else (f"has {found} {what}, more than {cap}")
        )
        super().__init__(f"the zip's directory {said}")
        self.what, self.found, self.cap, self.lying = what, found, cap, lying


def count_entries(file: BinaryIO, *, max_entries: int, max_bytes: int) -> int:
    """The number of entries in the central directory of the zip ``file`` (seekable).

    Raises :class:`ZipDirectoryError` if it declares or holds more than
    ``max_entries``, or takes more than ``max_bytes``; ``zipfile.BadZipFile`` if
    it is not a zip. Leaves ``file`` at its start.
    """
    end = zipfile._EndRecData(file)  # zipfile's own reader of the end record it then uses
    if end is None:
        raise zipfile.BadZipFile("File is not a zip file")
    declared, size = end[zipfile._ECD_ENTRIES_TOTAL], end[zipfile._ECD_SIZE]
    if declared > max_entries:
        raise ZipDirectoryError("entries", declared, max_entries)
    if size > max_bytes:
        raise ZipDirectoryError("bytes", size, max_bytes)
    start = end[zipfile._ECD_LOCATION] - size
    if end[zipfile._ECD_SIGNATURE] == zipfile.stringEndArchive64:
        start -= _ZIP64_TRAILER
    if start < 0:
        raise zipfile.BadZipFile("the central directory lies before the file's start")
    file.seek(start)
    directory = file.read(size)
    count = offset = 0
    while offset < len(directory):
        if offset + _RECORD.size > len(directory):
            raise zipfile.BadZipFile("truncated central directory")
        signature, name, extra, comment = _RECORD.unpack_from(directory, offset)
        if signature != _RECORD_SIGNATURE:
            raise zipfile.BadZipFile("bad magic number for central directory")
        count += 1
        if count > max_entries:
            raise ZipDirectoryError("entries", declared, max_entries, lying=True)
        offset += _RECORD.size + name + extra + comment
    file.seek(0)
    return count
