"""What a native FMU export needs from a block: variables, C sources, compile-time settings.

A block type that can be exported natively has a function here that turns a
block into a :class:`NativeModel`: the FMU's variables (from the block's
ports and parameters, with their units and descriptions), the C sources of its
model core (generated from the block's one source of truth, never a second
hand-written copy of its equations) and the ``#define`` lines of
``model_config.h`` (start values, GUID).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from blocks.engine.block import Block
from fmu.errors import FMUExportError
from fmu.export.variables import ExportVariable

#: The FMI glue and the model-core interface, shipped with this package.
NATIVE_DIR = Path(__file__).resolve().parent.parent / "native"


@dataclass
class NativeModel:
    """A block ready to be compiled into an FMU."""

    model_name: str
    description: str
    step_size: float
    variables: list[ExportVariable]
    sources: list[Path]
    headers: list[Path]
    config: dict[str, str] = field(default_factory=dict)
    feedthrough: bool = False

    @property
    def model_identifier(self) -> str:
        """The model name as a C identifier: the binary's file name."""
        name = "".join(c if c.isalnum() or c == "_" else "_" for c in self.model_name)
        return name if name and not name[0].isdigit() else "m_" + name


def native_exporters() -> dict[str, Callable[[Block, str], NativeModel]]:
    """Block type name -> function making its :class:`NativeModel`."""
    from fmu.export.arm import arm_model

    return {"two_link_arm": arm_model}


def native_model(block: Block, name: str) -> NativeModel:
    """The :class:`NativeModel` of ``block`` (named ``name`` in its diagram)."""
    exporters = native_exporters()
    exporter = exporters.get(block.type_name)
    if exporter is None:
        raise FMUExportError(
            f"block {name!r} of type {block.type_name or type(block).__name__!r} has no native "
            f"FMU export; block types that have one: {', '.join(sorted(exporters))} "
            "(any Python block can go through pythonfmu instead, for Python hosts only)",
            block=name,
        )
    return exporter(block, name)
