"""An SSP system as blocks reads and writes it: components, connectors, connections, values.

One flat system of FMU components (what :mod:`fmu.ssp.writer` writes and
:mod:`fmu.ssp.reader` reads back). Each item keeps the line it was read from,
so that a later mistake (a connector the FMU does not have) can say where.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fmu.ssp.namespaces import FMU_TYPE

#: The SI exponents of an ssc:BaseUnit, in the order the standard lists them.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

Value = float | int | bool | str


@dataclass(frozen=True)
class Connector:
    """A connector: a variable of the component's FMU, by name, with its kind and type.

    ``type`` is the SSP type element (``Real``, ``Integer``, ``Boolean``,
    ``String``, ``Enumeration``, ``Binary``) or None when the SSD gives none.
    """

    name: str
    kind: str
    type: str | None = "Real"
    unit: str | None = None
    line: int = 0


@dataclass(frozen=True)
class Parameter:
    """A value a parameter binding gives to a variable of a component (a parameter or a start)."""

    name: str
    type: str
    value: Value
    unit: str | None = None
    line: int = 0


@dataclass
class Component:
    """An FMU component: its name in the system, its source in the package, its interface."""

    name: str
    source: str
    connectors: list[Connector] = field(default_factory=list)
    parameters: list[Parameter] = field(default_factory=list)
    type: str = FMU_TYPE
    implementation: str = "any"
    description: str = ""
    line: int = 0

    def connector(self, name: str) -> Connector | None:
        """The connector called ``name``, or None."""
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class Connection:
    """A connection from an output connector to an input connector (data-flow order)."""

    source_element: str
    source_connector: str
    target_element: str
    target_connector: str
    line: int = 0

    def __str__(self) -> str:
        return (
            f"{self.source_element}.{self.source_connector} -> "
            f"{self.target_element}.{self.target_connector}"
        )


@dataclass(frozen=True)
class Unit:
    """An ssc:Unit: its name and its SI base-unit exponents, factor and offset."""

    name: str
    exponents: tuple[int, ...] = (0,) * len(BASE_UNITS)
    factor: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class RecordedSignal:
    """A signal a run of the package records: a connector (or array base) of a component."""

    element: str
    connector: str
    line: int = 0


@dataclass
class SystemStructure:
    """One SSD: a flat system of FMU components, its units and its default experiment.

    ``recorded`` is None when the SSD does not say what to record (then a run
    records every output connector).
    """

    name: str
    system: str
    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    units: dict[str, Unit] = field(default_factory=dict)
    start_time: float | None = None
    stop_time: float | None = None
    recorded: list[RecordedSignal] | None = None
    description: str = ""
    generation_tool: str = ""

    def component(self, name: str) -> Component | None:
        """The component called ``name``, or None."""
        return next((c for c in self.components if c.name == name), None)
