"""Writing an exported file (an FMU, an SSP package) whole, beside its target, then renaming it.

A reader of the target sees the old file or the new one, never half of one;
an error on the way leaves the target as it was and no temporary behind. The
file gets the mode any new file of the user gets (0666 less the umask), not the
0600 of :func:`tempfile.mkstemp`: an exported FMU is shared like any build product.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from blocks.engine.results_writing import current_umask


@contextmanager
def staged(target: Path) -> Iterator[Path]:
    """A new empty file beside ``target`` to write; it replaces ``target`` when the block ends.

    On an error (or an interrupt) the file is removed and ``target`` untouched.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    staging = Path(name)
    try:
        try:
            os.fchmod(handle, 0o666 & ~current_umask())
        finally:
            os.close(handle)
        yield staging
        os.replace(staging, target)
    except BaseException:
        staging.unlink(missing_ok=True)
        raise
