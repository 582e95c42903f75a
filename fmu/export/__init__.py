"""Exporting a block of a diagram as an FMU.

:func:`export_fmu` builds a native FMI 2.0 or 3.0 co-simulation FMU, compiled
with the system's C compiler from the block's generated C sources (see
:mod:`fmu.export.native`); it runs in any FMI host. Python blocks without a
native model can go through :mod:`fmu.export.python_fmu` (pythonfmu), whose
FMUs need a Python host.
"""

from __future__ import annotations

import os
from pathlib import Path

from blocks.engine.block import Block
from blocks.engine.diagram import Diagram
from fmu.errors import FMUExportError
from fmu.export.build import build_fmu
from fmu.export.native import native_model

FMI_VERSIONS = ("2.0", "3.0")


def export_fmu(
    diagram_or_block: Diagram | Block,
    block_name: str,
    path: str | os.PathLike,
    fmi_version: str = "2.0",
) -> Path:
    """Write block ``block_name`` of ``diagram_or_block`` as a native co-simulation FMU at ``path``.

    With a :class:`Block`, ``block_name`` is the model's name. The FMU's
    inputs, outputs and parameters carry the block's port and parameter names,
    units and descriptions; its communication step is whatever the importer
    chooses (the block's ``dt`` is the default experiment's step size).
    """
    if fmi_version not in FMI_VERSIONS:
        raise FMUExportError(f"fmi_version must be one of {', '.join(FMI_VERSIONS)}")
    if isinstance(diagram_or_block, Diagram):
        blocks = diagram_or_block.blocks
        if block_name not in blocks:
            raise FMUExportError(
                f"the diagram has no block {block_name!r}; its blocks are {', '.join(blocks)}",
                block=block_name,
            )
        block = blocks[block_name]
    else:
        block = diagram_or_block
    return build_fmu(native_model(block, block_name), path, fmi_version)


__all__ = ["FMI_VERSIONS", "export_fmu"]
