"""Parameter sweeps: many runs of one diagram, cut into chunks of members, results in Zarr.

- :mod:`blocks.sweep.spec`: what a sweep varies (grids, samples), measures and keeps;
- :mod:`blocks.sweep.metrics`: metrics, expressions over a run's signals, per member;
- :mod:`blocks.sweep.reducers`: the metrics reduced as the rows come (online);
- :mod:`blocks.sweep.chunk_rows`: what a chunk's run keeps of its rows (its metrics' state);
- :mod:`blocks.sweep.plan`: :func:`plan_sweep`, the sweep cut into picklable chunk tasks;
- :mod:`blocks.sweep.chunk`: :func:`run_chunk`, one chunk as one members run (in a worker);
- :mod:`blocks.sweep.store`: :class:`SweepStore`, the results written chunk by chunk;
- :mod:`blocks.sweep.distributed`: the chunks run on a Dask cluster.

The names below are imported on first use, so that reading a diagram file's
``sweep:`` section loads none of xarray, zarr or dask.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "SweepSpec": "blocks.sweep.spec",
    "plan_sweep": "blocks.sweep.plan",
    "SweepPlan": "blocks.sweep.plan",
    "ChunkTask": "blocks.sweep.plan",
    "run_chunk": "blocks.sweep.chunk",
    "ChunkResult": "blocks.sweep.chunk",
    "SweepStore": "blocks.sweep.store",
    "SweepStoreError": "blocks.sweep.store",
    "to_grid": "blocks.sweep.store",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'blocks.sweep' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
