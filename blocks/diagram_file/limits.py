"""The caps of the YAML front end: how big a diagram file, a run, a system may be.

A short text can ask for a huge amount of work (aliases that multiply nodes,
a duration of 1e308 s, a transfer function of degree 10^6). Each cap here is
far beyond any real diagram and is named in the message that refuses a file
over it, so that a small input never costs hours or the machine's memory.
"""

from __future__ import annotations

import shutil
import tempfile

from blocks.engine.simulator import MAX_TICKS as ENGINE_MAX_TICKS

#: Most YAML nodes a diagram file (or a ``--set`` value) may expand to beyond one per
#: character of its text (aliases multiply nodes; see ``locate.node_cap``).
MAX_NODES = 200_000
#: Deepest nesting of lists and mappings in a diagram file (no value needs more than a few).
MAX_DEPTH = 50
#: Most blocks in one diagram file.
MAX_BLOCKS = 100_000
#: Widest port (components of one signal).
MAX_WIDTH = 1_000_000
#: Largest whole-number parameter (a width, a count of samples or substeps), checked before
#: the block is built: a block allocates vectors of its width as it is built.
MAX_COUNT = MAX_WIDTH
#: Most base ticks of a run (10^15: years of computing at any speed): the engine's own cap,
#: checked here at the duration's line.
MAX_TICKS = ENGINE_MAX_TICKS
#: Highest order of an LTI literal (degree of a transfer function, states of a state space).
MAX_LTI_ORDER = 200
#: Name comparisons a file's "did you mean" suggestions may cost in all (see ``hints``).
HINT_BUDGET = 500_000
#: Bytes of a recorded value (float64).
BYTES_PER_VALUE = 8


def tick_count(duration: float, base_step: float) -> float:
    """About how many base ticks a run of ``duration`` s takes (a float: it may be huge)."""
    return duration / base_step + 1


#: Disk a recorded value takes at most: the run's temporary file and the npz (8 bytes
#: each) and the CSV (up to 24 characters and a comma).
DISK_BYTES_PER_VALUE = 8 + 8 + 25


def recorded_bytes(rows: float, components: int, members: int = 1) -> float:
    """The disk the recorded rows take: rows × (components + the time) × members × 41 bytes."""
    return rows * (components + 1) * DISK_BYTES_PER_VALUE * max(members, 1)


def free_disk() -> int | None:
    """Bytes free where a run keeps its rows (the temporary folder), or None if unknown."""
    try:
        return shutil.disk_usage(tempfile.gettempdir()).free
    except OSError:
        return None


def size_text(n_bytes: float) -> str:
    """``n_bytes`` as a short text in powers of 1024: ``3.2 GiB``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n_bytes < 1024 or unit == "PiB":
            return f"{n_bytes:.3g} {unit}"
        n_bytes /= 1024
    return f"{n_bytes:.3g} PiB"  # pragma: no cover
