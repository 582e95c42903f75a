"""FMU co-simulation for blocks: run any FMU as a block, export blocks as FMUs.

* :class:`fmu.block.FMUBlock` (block type ``fmu``): an FMI 2.0 / 3.0 FMU,
  co-simulation or model exchange, as a block of a diagram;
* :func:`fmu.export.export_fmu`: a block of a diagram as a native FMU.

This package builds on the engine (:mod:`blocks.engine`); the engine knows
nothing of it. The block type reaches the registry through the entry point
group ``blocks.block_types``.
"""

from fmu.block import FMUBlock
from fmu.errors import FMUError, FMUExportError, FMUFileError
from fmu.export import export_fmu

__all__ = ["FMUBlock", "FMUError", "FMUExportError", "FMUFileError", "export_fmu"]
