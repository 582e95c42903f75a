"""The part of a diagram an FMU is made of, and the variables it shows the outside.

A group is one block or several blocks of a diagram. Its sub-diagram holds the
blocks and the connections among them; every input port driven from outside
the group (or by nothing) is driven by an :class:`~blocks.engine.inport.Inport`
instead, whose value the FMU's input variables set. Its outputs are the output
ports that feed a block outside the group (recorders included) or nothing at
all; for a single block, all of them.

Variable names: for a single block its port names, ``q[1]``, ``Fa[2]`` (the
names a block's own FMU has always had); for a group the endpoints,
``controller.Fa[1]``, so that a name says which block it belongs to.
Parameters follow the same rule (``ke`` or ``arm.ke``); see
:mod:`fmu.export.parameters` for which become FMU parameters.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.inport import Inport
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import resolve_base_step
from blocks.errors import BlocksError
from fmu.errors import FMUExportError


@dataclass(frozen=True)
class InterfaceVariable:
    """One scalar variable of the FMU and where it is in the diagram.

    ``block``/``port`` is the endpoint of an input or output (``index`` its
    1-based component) or the block of a parameter (``port`` is then the
    parameter's name and ``index`` its component, 0 for a scalar).
    """

    name: str
    causality: str  # input, output or parameter
    block: str
    port: str
    index: int
    unit: str = ""
    description: str = ""
    start: float | None = None


@dataclass
class Group:
    """The blocks of a group, their sub-diagram and its open ports.

    ``inports`` maps each Inport of ``sub`` to the input endpoint it stands
    for; ``outputs`` lists the exposed output endpoints in variable order.
    """

    diagram: Diagram
    names: list[str]
    sub: Diagram
    base_step: float
    inports: dict[str, Endpoint] = field(default_factory=dict)
    outputs: list[Endpoint] = field(default_factory=list)

    @property
    def single(self) -> bool:
        """Whether the group is one block (its variables are named after its ports)."""
        return len(self.names) == 1

    def variable_name(self, block: str, item: str) -> str:
        """The FMU name of ``item`` (``port[i]`` or a parameter) of ``block``."""
        return item if self.single else f"{block}.{item}"

    def port_variables(self) -> list[InterfaceVariable]:
        """The input and output variables, inputs first, in diagram order."""
        rows: list[InterfaceVariable] = []
        for end in self.inports.values():
            port = self.diagram.blocks[end.block].input_port(end.port)
            rows += _components(self, end, port, "input", 0.0)
        for end in self.outputs:
            port = self.diagram.blocks[end.block].output_port(end.port)
            rows += _components(self, end, port, "output", None)
        return rows


def _components(group: Group, end: Endpoint, port, causality: str, start) -> list:
    return [
        InterfaceVariable(
            group.variable_name(end.block, f"{end.port}[{i}]"),
            causality,
            end.block,
            end.port,
            i,
            unit=port.unit,
            description=f"{port.description} ({i})" if port.description else "",
            start=start,
        )
        for i in range(1, port.width + 1)
    ]


def group_of(diagram: Diagram, names: Sequence[str], base_step: float | None = None) -> Group:
    """The :class:`Group` of blocks ``names`` of ``diagram``.

    ``base_step`` (s) is the tick of the exported program and the FMU's
    communication step; by default the diagram's own (the largest step that
    divides every period), so the blocks run in the FMU as they do in the diagram.
    """
    names = list(dict.fromkeys(names))
    if not names:
        raise FMUExportError("no blocks to export")
    for name in names:
        if name not in diagram.blocks:
            raise FMUExportError(
                f"the diagram has no block {name!r}; its blocks are {', '.join(diagram.blocks)}",
                block=name,
            )
        block = diagram.blocks[name]
        if isinstance(block, Recorder):
            raise FMUExportError(
                f"block {name!r} is a recorder; it has nothing to export", block=name
            )
        if block.is_continuous:
            raise FMUExportError(
                f"block {name!r} is continuous; the solver is not generated as C, so it "
                "cannot be exported natively (give it a sample time, dt > 0)",
                block=name,
            )
    chosen = set(names)
    sub = Diagram(_model_name(names, diagram), diagram.description)
    for name in names:
        sub.add(name, diagram.blocks[name])
    group = Group(diagram, names, sub, base_step or _base_step(diagram, sub))
    taken = set(names)
    for name in names:
        block = diagram.blocks[name]
        for port in block.input_ports:
            end = Endpoint(name, port.name)
            driver = diagram.driver(end)
            if driver is not None and driver.block in chosen:
                sub.connect(driver, end)
                continue
            inport = _free_name(f"_in_{name}_{port.name}", taken)
            sub.add(inport, Inport(port.width, 0.0, port.unit, port.description))
            sub.connect(Endpoint(inport, "y"), end)
            group.inports[inport] = end
    readers: dict[Endpoint, list[str]] = {}
    for connection in diagram.connections:
        readers.setdefault(connection.source, []).append(connection.target.block)
    for name in names:
        for port in diagram.blocks[name].output_ports:
            end = Endpoint(name, port.name)
            consumers = readers.get(end, [])
            if group.single or not consumers or any(b not in chosen for b in consumers):
                group.outputs.append(end)
    return group


def _model_name(names: list[str], diagram: Diagram) -> str:
    return names[0] if len(names) == 1 else f"{diagram.name}_part"


def _free_name(stem: str, taken: set[str]) -> str:
    name, n = stem, 1
    while name in taken:
        name, n = f"{stem}_{n}", n + 1
    taken.add(name)
    return name


def _base_step(diagram: Diagram, sub: Diagram) -> float:
    for whole in (diagram, sub):
        try:
            return resolve_base_step(whole, None)
        except BlocksError:
            continue
    raise FMUExportError(
        "no block of the diagram has a sample time: give the base step (the FMU's "
        "communication step)"
    )
