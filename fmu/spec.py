"""Everything an fmu block knows about its FMU before running it, from the archive alone.

:func:`read_spec` checks the archive (safe to unpack, a binary for this
platform present), reads and validates the model description, chooses the
interface and maps the ports and start values. It unpacks nothing and loads
no binary: this is what ``blocks check`` and ``blocks show`` do. An isolated
block's child process calls it again with the same arguments.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription

from fmu.archive import binary_member, check_archive
from fmu.description import load_description
from fmu.errors import FMUFileError
from fmu.model_exchange import DEFAULT_ATOL, DEFAULT_RTOL, DEFAULT_SOLVER
from fmu.ports import MappedPort, PortSpec, VariableIndex, feedthrough, map_ports
from fmu.scratch import sweep_once
from fmu.start_values import StartValue, resolve_start_values

INTERFACES = ("auto", "CoSimulation", "ModelExchange")
OUTPUT_CAUSALITIES = ("output", "local", "calculatedParameter", "parameter")


@dataclass
class FMUSpec:
    """An FMU as a block will run it: file, description, interface, ports, start values.

    ``path`` is the FMU file and ``label`` its name in messages; ``kind`` is
    ``CoSimulation`` or ``ModelExchange``; ``dt`` the communication step (s).
    A model-exchange FMU is integrated by ``solver`` (``dopri5``, ``dop853``,
    ``rk4``) with tolerances ``rtol``, ``atol`` (states' units) and steps of at
    most (``rk4``: exactly) dt/``substeps`` (see :mod:`fmu.model_exchange`).
    """

    path: str
    label: str
    md: ModelDescription
    kind: str
    inputs: tuple[MappedPort, ...]
    outputs: tuple[MappedPort, ...]
    starts: list[StartValue]
    dt: float
    substeps: int
    solver: str = DEFAULT_SOLVER
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL

    @property
    def feedthrough(self) -> dict[str, list[str]]:
        """Input ports each output port depends on directly (``ModelStructure``)."""
        return feedthrough(self.md, self.inputs, self.outputs)


def read_spec(
    path: str,
    dt: float,
    inputs: PortSpec,
    outputs: PortSpec,
    start_values: Mapping[str, Any],
    interface: str,
    substeps: int,
    solver: str = DEFAULT_SOLVER,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
) -> FMUSpec:
    """The :class:`FMUSpec` of the FMU at ``path``; FMUFileError naming the file otherwise."""
    label = Path(path).name
    sweep_once()  # folders left by killed processes
    members = check_archive(path)  # before anything reads the zip
    md = load_description(str(path), label)
    kind = choose_interface(md, interface, label)
    impl = md.coSimulation if kind == "CoSimulation" else md.modelExchange
    binary_member(members, md.fmiVersion, impl.modelIdentifier, label)
    index = VariableIndex(md, label)
    in_ports = map_ports(index, inputs, ("input",), "input")
    out_ports = map_ports(index, outputs, OUTPUT_CAUSALITIES, "output")
    starts = resolve_start_values(index, start_values)
    return FMUSpec(
        str(path), label, md, kind, in_ports, out_ports, starts, dt, substeps, solver, rtol, atol
    )


def choose_interface(md: ModelDescription, interface: str, label: str) -> str:
    """``CoSimulation`` or ``ModelExchange``: the one asked for, or the first offered."""
    offered = [
        name
        for name, impl in (("CoSimulation", md.coSimulation), ("ModelExchange", md.modelExchange))
        if impl is not None
    ]
    if interface == "auto":
        if not offered:
            raise FMUFileError(label, "offers neither co-simulation nor model exchange")
        return offered[0]
    if interface not in offered:
        raise FMUFileError(
            label, f"has no {interface} interface; it offers {', '.join(offered) or 'none'}"
        )
    return interface
