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

A subsystem instance named alone (``controller``) is the part of all its blocks with
its declared interface: one input per interface input (``xd[1]``, feeding every inner
input the port drives), one output per interface output (``Fa[1]``), nothing else;
its parameters are named inside it (``impedance.M``). Among several names, a
subsystem stands for its blocks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from blocks.codegen.errors import CodegenError
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.inport import Inport
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import resolve_base_step
from blocks.engine.subsystem import SubsystemNode, find_block, signal_end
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
    for; ``outputs`` lists the exposed output endpoints in variable order. For
    a subsystem part, ``interface`` is the instance, and those endpoints are its
    interface ports (``controller.xd``, ``controller.Fa``).
    """

    diagram: Diagram
    names: list[str]
    sub: Diagram
    base_step: float
    inports: dict[str, Endpoint] = field(default_factory=dict)
    outputs: list[Endpoint] = field(default_factory=list)
    interface: SubsystemNode | None = None

    @property
    def single(self) -> bool:
        """Whether the group is one block (its variables are named after its ports)."""
        return len(self.names) == 1 and self.interface is None

    def variable_name(self, block: str, item: str) -> str:
        """The variable name of ``item`` (``port[i]`` or a parameter) of ``block``: ``item``
        for a single block and for a subsystem part's interface, else ``block.item``, the
        block named inside the subsystem of a subsystem part."""
        inside = self.interface.path if self.interface is not None else None
        if self.single or block == inside:
            return item
        if inside is not None and block.startswith(inside + "."):
            block = block[len(inside) + 1 :]
        return f"{block}.{item}"

    def flat_output(self, end: Endpoint) -> Endpoint:
        """The output port of ``sub`` that the output ``end`` (of :attr:`outputs`) is."""
        return signal_end(self.diagram, end)

    def port_variables(self) -> list[InterfaceVariable]:
        """The input and output variables, inputs first, in diagram order."""
        rows: list[InterfaceVariable] = []
        for end in self.inports.values():
            port = find_block(self.diagram, end.block).input_port(end.port)
            rows += _components(self, end, port, "input", 0.0)
        for end in self.outputs:
            port = find_block(self.diagram, end.block).output_port(end.port)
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
        if name not in diagram.blocks and _instance(diagram, name) is None:
            raise CodegenError(f"--without {name}: the diagram has no block {name!r}", block=name)
    left_out = set(_blocks_of(diagram, names))
    return [
        n for n, b in diagram.blocks.items() if n not in left_out and not isinstance(b, Recorder)
    ]


def _instance(diagram: Diagram, name: str) -> SubsystemNode | None:
    """The subsystem instance of scoped name ``name`` of the flat ``diagram``, or None."""
    node = diagram.hierarchy.find(name) if diagram.hierarchy is not None and name else None
    return node if node is not None and node.subsystem is not None else None


def _blocks_of(diagram: Diagram, names: Sequence[str]) -> list[str]:
    """``names`` with each subsystem instance among them replaced by its blocks."""
    out: list[str] = []
    for name in names:
        node = _instance(diagram, name) if name not in diagram.blocks else None
        out += node.all_blocks() if node is not None else [name]
    return out


def group_of(diagram: Diagram, names: Sequence[str], base_step: float | None = None) -> Group:
    """The :class:`Group` of blocks ``names`` of ``diagram``.

    ``base_step`` (s) is the tick of the generated program (an FMU's
    communication step); by default the diagram's own (the largest step that
    divides every period), so the blocks run in the program as they do in the diagram.
    """
    names = list(dict.fromkeys(names))
    if not names:
        raise CodegenError("no blocks to export")
    interface = _instance(diagram, names[0]) if len(names) == 1 else None
    names = list(dict.fromkeys(_blocks_of(diagram, names)))
    for name in names:
        if name not in diagram.blocks:
            there = _instances(diagram)
            raise CodegenError(
                f"the diagram has no block {name!r}; its blocks are {', '.join(diagram.blocks)}"
                + (f"; its subsystems {', '.join(there)}" if there else ""),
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
    model = interface.path if interface is not None else _model_name(names, diagram)
    sub = Diagram(model, diagram.description)
    for name in names:
        sub.add(name, diagram.blocks[name])
    group = Group(diagram, names, sub, base_step or _base_step(diagram, sub), interface=interface)
    taken = set(names)
    fed: set[Endpoint] = set()  # inner inputs an interface input drives
    for port in interface.inputs.values() if interface is not None else ():
        inport = _free_name(f"_in_{port.name}", taken)
        sub.add(inport, Inport(port.width, 0.0, port.unit))
        for end in port.flat:
            sub.connect(Endpoint(inport, "y"), end)
        fed.update(port.flat)
        group.inports[inport] = Endpoint(interface.path, port.name)
    for name in names:
        block = diagram.blocks[name]
        for port in block.input_ports:
            end = Endpoint(name, port.name)
            driver = diagram.driver(end)
            if end in fed:
                continue
            if driver is not None and driver.block in chosen:
                sub.connect(driver, end)
                continue
            inport = _free_name(f"_in_{name}_{port.name}", taken)
            sub.add(inport, Inport(port.width, 0.0, port.unit, port.description))
            sub.connect(Endpoint(inport, "y"), end)
            group.inports[inport] = end
    if interface is not None:
        group.outputs = [Endpoint(interface.path, port) for port in interface.outputs]
        return group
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


def _instances(diagram: Diagram) -> list[str]:
    """The scoped names of the diagram's subsystem instances."""
    if diagram.hierarchy is None:
        return []
    return [n.path for n in diagram.hierarchy.walk() if n.subsystem is not None]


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
