"""How long a diagram file asks a run to be: refused past a tick cap, warned past the memory.

``check`` passes a file whose run would overflow or never end unless the
duration is weighed against the base step here: a count of ticks past
:data:`~blocks.diagram_file.limits.MAX_TICKS` is an error at the duration's
line; recorded rows that would not fit in the machine's memory are a warning
there, with the estimate (rows × components × 8 bytes).
"""

from __future__ import annotations

import math

from blocks.diagram_file.limits import (
    MAX_TICKS,
    recorded_bytes,
    size_text,
    tick_count,
    total_memory,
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
    memory: int | None = None,
) -> str | None:
    """Refuse (into ``problems``) a run past the tick cap; the warning for its memory, if any.

    ``components`` is the total width of the recorded signals (0: nothing
    recorded); ``memory`` (bytes) defaults to the machine's.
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
    available = total_memory() if memory is None else memory
    if available is None or needed <= available:
        return None
    return (
        f"{where}: warning: the run records {rows:.3g} rows of {components} values "
        f"(about {size_text(needed)}), more than this machine's memory "
        f"({size_text(available)}); record less, or every few steps (record: {{dt: ...}})"
    )
