"""What a native FMU export compiles: variables, C sources, compile-time settings.

A :class:`NativeModel` is made by :mod:`fmu.export.program_model` for any
group of blocks whose math traces: the FMU's variables (from the blocks' ports
and parameters, with their units and descriptions), the generic model core,
the C generated from the blocks' one definition (never a second hand-written
copy of their equations) and the ``#define`` lines of ``model_config.h``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from fmu.export.variables import ExportVariable
from fmu.names import model_identifier

#: The FMI glue and the model-core interface, shipped with this package.
NATIVE_DIR = Path(__file__).resolve().parent.parent / "native"


@dataclass
class NativeModel:
    """A model ready to be compiled into an FMU.

    ``generated`` holds sources written for this model (file name -> C text);
    ``dependencies`` maps each output's value reference to those of the inputs
    it depends on directly (its ModelStructure), empty lists for none.
    """

    model_name: str
    description: str
    step_size: float
    variables: list[ExportVariable]
    sources: list[Path]
    headers: list[Path]
    config: dict[str, str] = field(default_factory=dict)
    generated: dict[str, str] = field(default_factory=dict)
    dependencies: dict[int, list[int]] = field(default_factory=dict)

    @property
    def model_identifier(self) -> str:
        """The model name as a C identifier: the binary's file name."""
        return model_identifier(self.model_name)
