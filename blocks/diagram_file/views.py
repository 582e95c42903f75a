"""What a drawing of a diagram with subsystems shows: its top level, some subsystems opened.

A diagram with subsystems is drawn at its top level as written: each subsystem one box
(its interface ports on its sides, labelled by its type, the component's name). A
subsystem *opened* is drawn in place: its blocks under their scoped names
(``controller.impedance``) where its box was, the wires through its border joined, as
:func:`~blocks.engine.subsystem.flatten` joins them; opening one opens the subsystems
around it. ``blocks show --expand NAME`` opens NAME, ``--depth N`` every subsystem up
to N levels deep (``--depth 1``: those of the top level).

The *inside* of a subsystem instance (:func:`level_diagram`) is its own level drawn
alone, as the report page shows it on a click: the blocks written in it under their
scoped names, the subsystems in it boxes, and each interface port a terminal
(:class:`InterfaceTerminal`) where the wires through its border begin or end.
"""

from __future__ import annotations

from collections.abc import Iterable

from blocks.engine.block import Block, Port
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.recorder import Recorder
from blocks.engine.subsystem import InterfacePort, SubsystemNode, flatten
from blocks.errors import DiagramError


def drawn_diagram(diagram: Diagram, expand: Iterable[str] = (), depth: int = 0) -> Diagram:
    """The diagram a drawing of the flat ``diagram`` shows: its top level with the subsystems
    ``expand`` (scoped names) and all those at most ``depth`` levels deep opened, the other
    subsystems boxes, no recorder. A diagram written flat is itself; the diagram returned
    has no ``hierarchy`` (its subsystems left closed are boxes, not levels), so that it is
    drawn as it is.

    DiagramError naming the subsystems there are when a name of ``expand`` is none.
    """
    if depth < 0:
        raise DiagramError(f"the depth of the drawing must be 0 or more, got {depth}")
    hierarchy: SubsystemNode | None = diagram.hierarchy
    expand = list(expand)
    if hierarchy is None:
        if expand:
            raise DiagramError(
                f"--expand {expand[0]}: the diagram {diagram.name!r} has no subsystems"
            )
        return diagram
    opened = {n.path for n in hierarchy.walk() if n.subsystem and _level(n.path) <= depth}
    for name in expand:
        node = hierarchy.find(name)
        if node is None or node.subsystem is None:
            there = ", ".join(subsystem_names(hierarchy))
            raise DiagramError(
                f"--expand {name}: no subsystem {name!r} in {diagram.name!r}; its subsystems "
                f"are {there}"
            )
        parts = name.split(".")
        opened.update(".".join(parts[: i + 1]) for i in range(len(parts)))
    drawn = flatten(hierarchy.diagram.without_recorders(), opened.__contains__)
    drawn.hierarchy = None  # what is drawn, as it is: drawn again, it is drawn the same
    return drawn


def subsystem_names(hierarchy: SubsystemNode) -> list[str]:
    """The scoped names of every subsystem instance, outermost first."""
    return [n.path for n in hierarchy.walk() if n.subsystem is not None]


def _level(path: str) -> int:
    """How deep the instance ``path`` is: 1 for a subsystem of the top level."""
    return path.count(".") + 1


class InterfaceTerminal(Block):
    """An interface port of a subsystem drawn inside it: an input is a terminal with one
    output (the signal that comes in through the border), an output one with one input.
    Only drawn, never run."""

    type_name = "interface"

    def __init__(self, port: InterfacePort, *, output: bool, of: str) -> None:
        self.port, self.output_side, self.of = port, output, of
        ports = [Port(port.name, port.width, port.unit)]
        super().__init__(
            inputs=ports if output else [], outputs=[] if output else ports, feedthrough=True
        )

    @property
    def caption(self) -> str:
        """What the terminal is, under its name in a drawing."""
        return f"{'output' if self.output_side else 'input'} of {self.of}"

    def output(self, t, state, inputs):  # pragma: no cover - drawn, never run
        raise DiagramError("an interface terminal is only drawn")


def level_diagram(diagram: Diagram, path: str) -> Diagram:
    """The inside of the subsystem instance ``path`` of the flat ``diagram``, to draw alone:
    the blocks written in it under their scoped names (``controller.impedance``), the
    subsystems in it boxes of their scoped names, an :class:`InterfaceTerminal` per
    interface port named ``PATH.PORT`` (``controller.xd``; ``PATH.PORT_input`` or
    ``_output`` and a number where an inner block has that name) wired where the port is
    wired inside. No recorder, no ``hierarchy``.

    DiagramError naming the subsystems there are when ``path`` is none.
    """
    hierarchy = diagram.hierarchy
    node = hierarchy.find(path) if hierarchy is not None and path else None
    if node is None or node.subsystem is None:
        there = ", ".join(subsystem_names(hierarchy)) if hierarchy is not None else "none"
        raise DiagramError(f"no subsystem {path!r} in {diagram.name!r}; its subsystems are {there}")
    alone = Diagram(path)
    alone.add(path, node.subsystem)
    inside = flatten(alone, lambda name: name == path)
    view = inside.hierarchy.children[path]
    level = Diagram(f"{diagram.name}: {path}", node.diagram.description)
    for name, block in inside.blocks.items():
        if not isinstance(block, Recorder):
            level.add(name, block)
    terminals: list[tuple[str, InterfacePort, bool]] = []
    for port in view.inputs.values():
        terminals.append((_free_name(level, path, port.name, "input"), port, False))
        level.add(terminals[-1][0], InterfaceTerminal(port, output=False, of=path))
    for port in view.outputs.values():
        terminals.append((_free_name(level, path, port.name, "output"), port, True))
        level.add(terminals[-1][0], InterfaceTerminal(port, output=True, of=path))
    for wire in inside.connections:
        if wire.source.block in level.blocks and wire.target.block in level.blocks:
            level.connect(wire.source, wire.target)
    for name, port, output in terminals:
        terminal = Endpoint(name, port.name)
        for end in (e for e in port.flat if e.block in level.blocks):
            level.connect(*((end, terminal) if output else (terminal, end)))
    return level


def _free_name(diagram: Diagram, path: str, port: str, side: str) -> str:
    """``PATH.PORT``, the name a terminal of the interface port ``port`` gets, unless a
    block of ``diagram`` has it (then ``PATH.PORT_SIDE``, and a number if need be)."""
    name, n = f"{path}.{port}", 1
    while name in diagram.blocks:
        name = f"{path}.{port}_{side}" + (str(n) if n > 1 else "")
        n += 1
    return name
