"""Zip archives made of a central directory alone, of any size, in a fraction of a second.

A reader that lists an archive (``zipfile.ZipFile``) parses its central
directory and nothing else, so an archive of a million members needs only a
million 47-byte directory records and an end record: :func:`directory_zip`
writes that, with the member count and the directory size it declares set
apart from the real ones (a lying archive), in the classic or the zip64 form.
"""

from __future__ import annotations

import struct
from pathlib import Path

_RECORD = struct.Struct("<4sHHHHHHIIIHHHHHII")
_END = struct.Struct("<4sHHHHIIH")
_END64 = struct.Struct("<4sQHHIIQQQQ")
_LOCATOR = struct.Struct("<4sIQI")


def directory_record(name: bytes) -> bytes:
    """One central directory record: a stored, empty file ``name`` at offset 0."""
    header = _RECORD.pack(b"PK\x01\x02", 20, 20, 0, 0, 0, 0, 0, 0, 0, len(name), 0, 0, 0, 0, 0, 0)
    return header + name


def directory_zip(
    path: Path,
    members: int,
    *,
    declared: int | None = None,
    declared_size: int | None = None,
    zip64: bool = False,
) -> Path:
    """An archive of ``members`` directory records (``m0000000`` ...) and its end record(s).

    ``declared`` and ``declared_size`` are what the end record says (default: the
    truth); ``zip64`` writes the zip64 end record and locator, as zip tools do
    past 65,535 members (and so does this).
    """
    records = b"".join(directory_record(b"m%07d" % i) for i in range(members))
    count = members if declared is None else declared
    size = len(records) if declared_size is None else declared_size
    zip64 = zip64 or count > 0xFFFF
    with open(path, "wb") as f:
        f.write(records)
        if zip64:
            end64_at = f.tell()
            f.write(_END64.pack(b"PK\x06\x06", 44, 45, 45, 0, 0, count, count, size, 0))
            f.write(_LOCATOR.pack(b"PK\x06\x07", 0, end64_at, 1))
            f.write(_END.pack(b"PK\x05\x06", 0, 0, 0xFFFF, 0xFFFF, 0xFFFFFFFF, 0xFFFFFFFF, 0))
        else:
            f.write(_END.pack(b"PK\x05\x06", 0, 0, count, count, size, 0, 0))
    return path
