"""FMU co-simulation for blocks: run any FMU as a block, export blocks as FMUs.

* :class:`fmu.block.FMUBlock` (block type ``fmu``): an FMI 2.0 / 3.0 FMU,
  co-simulation or model exchange, as a block of a diagram;
* :func:`fmu.export.export_fmu`: a block of a diagram as a native FMU.

This package builds on the engine (:mod:`blocks.engine`); the engine knows
nothing of it. The block type reaches the registry through the entry point
group ``blocks.block_types``. The names below are imported when first used, so
that a module of the package (the child process of an isolated FMU) does not
pull in the block library.
"""

from __future__ import annotations

from typing import Any

_WHERE = {
    "FMUBlock": "fmu.block",
    "FMUError": "fmu.errors",
    "FMUExportError": "fmu.errors",
    "FMUFileError": "fmu.errors",
    "export_fmu": "fmu.export",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'fmu' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_WHERE[name]), name)
