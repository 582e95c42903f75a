"""An SSP system as blocks reads and writes it: components, connectors, connections, values.

A system of FMU components, and of systems nested in it (a diagram's subsystems:
what :mod:`fmu.ssp.writer` writes and :mod:`fmu.ssp.reader` reads back). Each item
keeps the line it was read from, so that a later mistake (a connector the FMU does
not have) can say where.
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
    """A connection from an output connector to an input connector (data-flow order).

    An element ``""`` is the system the connection is written in: its own connector (an
    input of the system feeds its elements, an output is fed by one).
    """

    source_element: str
    source_connector: str
    target_element: str
    target_connector: str
    line: int = 0

    def __str__(self) -> str:
        def end(element: str, connector: str) -> str:
            return f"{element}.{connector}" if element else connector

        return (
            f"{end(self.source_element, self.source_connector)} -> "
            f"{end(self.target_element, self.target_connector)}"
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
class System:
    """A system nested in another (an ``ssd:System`` among its elements): its own connectors
    (inputs and outputs, what the system around it connects to), its components, the
    systems nested in it, and the connections written in it."""

    name: str
    connectors: list[Connector] = field(default_factory=list)
    components: list[Component] = field(default_factory=list)
    systems: list[System] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    description: str = ""
    line: int = 0

    def connector(self, name: str) -> Connector | None:
        """The system's own connector called ``name``, or None."""
        return next((c for c in self.connectors if c.name == name), None)

    def component(self, name: str) -> Component | None:
        """The component called ``name`` of this system (not of one nested in it), or None."""
        return next((c for c in self.components if c.name == name), None)

    def system(self, name: str) -> System | None:
        """The system called ``name`` nested in this one, or None."""
        return next((s for s in self.systems if s.name == name), None)


@dataclass
class SystemStructure:
    """One SSD: its system of FMU components (and systems nested in it), its units and its
    default experiment.

    ``components``, ``systems`` and ``connections`` are those of the SSD's system itself.
    An element of a nested system is named by its path (``controller.impedance``), as the
    diagram it is read into names its blocks. ``recorded`` is None when the SSD does not
    say what to record (then a run records every output connector).
    """

    name: str
    system: str
    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    systems: list[System] = field(default_factory=list)
    units: dict[str, Unit] = field(default_factory=dict)
    start_time: float | None = None
    stop_time: float | None = None
    recorded: list[RecordedSignal] | None = None
    description: str = ""
    generation_tool: str = ""

    def component(self, name: str) -> Component | None:
        """The component of path ``name`` (``arm``, ``controller.impedance``), or None."""
        return dict(self.all_components()).get(name)

    def levels(self) -> list[tuple[str, System | SystemStructure]]:
        """The SSD's system (path ``""``) and every system nested in it, by path, outermost
        first: what each holds is named relative to it."""
        found: list[tuple[str, System | SystemStructure]] = [("", self)]
        for path, level in found:  # grows while it is walked: breadth first
            found += [(f"{path}.{s.name}" if path else s.name, s) for s in level.systems]
        return found

    def all_components(self) -> list[tuple[str, Component]]:
        """Every component, of every level, by path."""
        return [
            (f"{path}.{c.name}" if path else c.name, c)
            for path, level in self.levels()
            for c in level.components
        ]
