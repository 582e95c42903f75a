"""The files a diagram file reads besides itself, and a digest of their contents.

The loader's :class:`~blocks.diagram_file.values.Reader` lists them as it reads
the file (``DiagramFile.files``): each value of a file-path parameter
(``from_file``'s table, an ``fmu``'s archive), as the block opens it, and the
source file of each Python module a ``module:function`` reference names. What
those modules import in turn is not listed. A sweep's fingerprint
(:mod:`blocks.sweep.plan`) covers their digests, so that a resumed sweep never
mixes results of two versions of a table.
"""

from __future__ import annotations

import hashlib
import os
import stat
from collections.abc import Iterable
from importlib.machinery import ModuleSpec

#: Bytes read at a time while a file is digested (memory stays bounded for any size).
BLOCK = 1 << 20


def module_file(spec: ModuleSpec | None) -> list[str]:
    """The source (or extension) file of a located module: none for a built-in one."""
    origin = getattr(spec, "origin", None)
    if spec is None or not spec.has_location or not origin or not os.path.isfile(origin):
        return []
    return [origin]


def file_digests(paths: Iterable[str]) -> dict[str, str]:
    """Each path (once, in order) -> ``sha256:HEX`` of its bytes, or what it is instead.

    A path that is missing, not a regular file (a FIFO, a device: never read)
    or unreadable gets ``missing``, ``not a regular file`` or ``unreadable``,
    so that the digest still changes when the file does.
    """
    found: dict[str, str] = {}
    for path in dict.fromkeys(paths):
        try:
            with open(path, "rb", opener=_regular_only) as f:
                digest = hashlib.sha256()
                while block := f.read(BLOCK):
                    digest.update(block)
            found[path] = f"sha256:{digest.hexdigest()}"
        except FileNotFoundError:
            found[path] = "missing"
        except _NotRegular:
            found[path] = "not a regular file"
        except OSError:
            found[path] = "unreadable"
    return found


class _NotRegular(OSError):
    pass


def _regular_only(path: str, flags: int) -> int:
    """Open ``path`` without blocking (a FIFO), and only if it is a regular file."""
    fd = os.open(path, flags | os.O_NONBLOCK)
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise _NotRegular(path)
    return fd
