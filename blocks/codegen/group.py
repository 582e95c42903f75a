"""The part of a diagram that is generated as C (an FMU, standalone code), and its interface.

A group is one block or several blocks of a diagram: the part that
``blocks fmu export`` and ``blocks codegen`` make a program of, chosen by one
code path (:func:`selected_names`, :func:`group_of`). Its sub-diagram holds the
blocks and the connections among them; every input port driven from outside
the group (or by nothing) is driven by an :class:`~blocks.engine.inport.Inport`
instead, whose value the program's inputs set. Its outputs are the output
ports that feed a block outside the group (recorders included) or nothing at
all; for a single block, all of them.

Variable names: for a single block its port names, ``q[1]``, ``Fa[2]`` (the
names a block's own FMU has always had); for a group the endpoints,
``controller.Fa[1]``, so that a name says which block it belongs to.
Parameters follow the same rule (``ke`` or ``arm.ke``); see
:mod:`blocks.codegen.parameters` for which become parameters of the program.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from blocks.codegen.errors import CodegenError
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.inport import Inport
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import resolve_base_step
from blocks.errors import BlocksError


@dataclass(frozen=True)
class InterfaceVariable:
    """One scalar variable of the part (an FMU variable, a member of generated C) and where
    it is in the diagram.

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
        """The variable name of ``item`` (``port[i]`` or a parameter) of ``block``."""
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


def selected_names(
    diagram: Diagram,
    block: str | None = None,
    blocks: str | Sequence[str] | None = None,
    without: str | Sequence[str] | None = None,
) -> list[str]:
    """The blocks of a part: ``block``, the ``blocks`` (``"a,b,c"`` or a list), or every
    block but the recorders and ``without``; exactly one of the three is given.

    The names given are checked by :func:`group_of`; those of ``without`` here.
    """
    given = [w for w, v in (("BLOCK", block), ("--blocks", blocks), ("--without", without)) if v]
    if len(given) != 1:
        raise CodegenError(
            "name the block (BLOCK), or the blocks (--blocks a,b,c), or the blocks to leave "
            "out (--without a,b): one of them"
        )
    if block:
        return [block]
    chosen = blocks or without
    names = [n.strip() for n in (chosen.split(",") if isinstance(chosen, str) else chosen)]
    names = [n for n in names if n]
    if not names:
        raise CodegenError(f"{given[0]} names no block")
    if blocks:
        return names
    for name in names:
        if name not in diagram.blocks:
            raise CodegenError(f"--without {name}: the diagram has no block {name!r}", block=name)
    return [n for n, b in diagram.blocks.items() if n not in names and not isinstance(b, Recorder)]


def group_of(diagram: Diagram, names: Sequence[str], base_step: float | None = None) -> Group:
    """The :class:`Group` of blocks ``names`` of ``diagram``.

    ``base_step`` (s) is the tick of the generated program (an FMU's
    communication step); by default the diagram's own (the largest step that
    divides every period), so the blocks run in the program as they do in the diagram.
    """
    names = list(dict.fromkeys(names))
    if not names:
        raise CodegenError("no blocks to export")
    for name in names:
        if name not in diagram.blocks:
            raise CodegenError(
                f"the diagram has no block {name!r}; its blocks are {', '.join(diagram.blocks)}",
                block=name,
            )
        block = diagram.blocks[name]
        if isinstance(block, Recorder):
            raise CodegenError(
                f"block {name!r} is a recorder; it has nothing to export", block=name
            )
        if block.is_continuous:
            raise CodegenError(
                f"block {name!r} is continuous; the solver is not generated as C (no "
                "integration method, fixed-step rk4 included, has a C form), so it cannot be "
                "generated: give it a sample time, dt > 0",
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
    raise CodegenError(
        "no block of the diagram has a sample time: give the base step (the program's "
        "tick, an FMU's communication step)"
    )
