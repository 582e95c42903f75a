"""How long a diagram file asks a run to be: refused past a tick cap, warned past the disk.

``check`` passes a file whose run would overflow or never end unless the
duration is weighed against the base step here: a count of ticks past
:data:`~blocks.diagram_file.limits.MAX_TICKS` is an error at the duration's
line; recorded rows that would not fit on the disk are a warning there, with the
estimate (rows × components × 41 bytes: the run keeps its rows in memory up to a
budget and in a temporary file beyond it, then writes the npz and the CSV).
"""

from __future__ import annotations

import math

from blocks.diagram_file.limits import (
    MAX_TICKS,
    free_disk,
    recorded_bytes,
    size_text,
    tick_count,
)
from blocks.diagram_file.locate import Mark
from blocks.diagram_file.problems import Problems


def check_run_size(
    duration: float,
    base_step: float,
    where: Mark,
    problems: Problems,
    *,
    components: int,
    record_period: float | None = None,
    members: int = 1,
    disk: int | None = None,
) -> str | None:
    """Refuse (into ``problems``) a run past the tick cap; the warning for its disk, if any.

    ``components`` is the total width of the recorded signals (0: nothing
    recorded); ``disk`` (bytes free) defaults to the temporary folder's.
    """
    ticks = tick_count(duration, base_step)
    if not math.isfinite(ticks) or ticks > MAX_TICKS:
        problems.add(
            f"duration {duration:g} s: more than {MAX_TICKS:.0e} base steps of "
            f"{base_step:g} s, the cap of a run",
            where,
        )
        return None
    if not components:
        return None
    step = max(record_period or base_step, base_step)
    rows = math.floor(duration / step) + 1
    needed = recorded_bytes(rows, components, members)
    available = free_disk() if disk is None else disk
    if available is None or needed <= available:
        return None
    return (
        f"{where}: warning: the run records {rows:.3g} rows of {components} values "
        f"(about {size_text(needed)} on disk), more than the disk has free "
        f"({size_text(available)}); record less, or every few steps (record: {{dt: ...}})"
    )
