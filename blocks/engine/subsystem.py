"""Subsystems: a diagram used as one block of another, flattened before it runs.

A :class:`Subsystem` wraps an inner :class:`~blocks.engine.diagram.Diagram` and declares
its interface: each input port of the subsystem drives one or more inner input ports,
each output port is one inner output port. In the diagram that contains it, it is a block
like any other (its ports are wired and their widths checked as any block's); it never
runs. :func:`flatten` replaces every subsystem, however deep, by its inner blocks, named
by their path (``controller.impedance``, :mod:`blocks.engine.scoped_names`), with the wires
through the borders joined, so that the scheduler, every engine, the tracer, members,
analysis and the exporters see one flat diagram and have no second code path.

Beside the flat diagram, :func:`flatten` keeps the hierarchy as plain data
(:class:`SubsystemNode`, ``flat.hierarchy``): for every subsystem instance, the level as
written (its diagram, its subsystems unflattened, for a drawing of that level), the flat
names of the blocks written at that level, the flat wires written there, and where each
interface port maps in the flat diagram, for the drawing, the exporters and the analysis
of one subsystem.

>>> from blocks import Diagram
>>> from blocks.library import Constant, Gain
>>> inner = Diagram("double")
>>> _ = inner.add("g", Gain(2.0))
>>> outer = Diagram("outer")
>>> _ = outer.add("c", Constant(3.0))
>>> _ = outer.add("twice", Subsystem(inner, inputs={"u": "g.u"}, outputs={"y": "g.y"}))
>>> outer.connect("c.y", "twice.u")
>>> flat = flatten(outer)
>>> list(flat.blocks), [str(c) for c in flat.connections]
(['c', 'twice.g'], ['c.y -> twice.g.u'])
>>> flat.hierarchy.children["twice"].outputs["y"].flat
(Endpoint(block='twice.g', port='y'),)
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from blocks.engine.block import Block, Port
from blocks.engine.diagram import Connection, Diagram, Endpoint
from blocks.engine.scoped_names import join, split_last
from blocks.errors import DiagramError, WiringError

#: Deepest nesting of subsystems (a subsystem in a subsystem in ...): far beyond any real
#: model, and a bound on the work an include cycle written in Python could ask for.
MAX_DEPTH = 16


class Subsystem(Block):
    """A diagram used as a block: its ``inputs`` drive inner inputs, its ``outputs`` are inner
    outputs. Flattened before a run (:func:`flatten`); it has no behaviour of its own.

    Parameters
    ----------
    diagram
        The inner diagram. It records nothing itself (record ``name.inner_block.port`` in
        the diagram that contains the subsystem).
    inputs
        Interface input -> the inner input port it drives (``"xi.u1"``) or a list of them;
        its width is theirs (they must agree).
    outputs
        Interface output -> the inner output port it is (``"controller.Fa"``).
    units
        A unit per interface port name (both kinds), where the inner port gives none or
        another; by default the inner port's.
    label
        What the subsystem is, for drawings and messages (a component's name); default
        the inner diagram's name.
    parameters
        The values its parameters took (a diagram file's subsystem: the mask), by name;
        information for metadata and for checking names like ``controller.Kp``.
    """

    type_name = "subsystem"

    def __init__(
        self,
        diagram: Diagram,
        inputs: Mapping[str, str | Sequence[str]] | None = None,
        outputs: Mapping[str, str] | None = None,
        units: Mapping[str, str] | None = None,
        label: str = "",
        parameters: Mapping[str, Any] | None = None,
    ) -> None:
        if not isinstance(diagram, Diagram):
            raise DiagramError(f"a Subsystem wraps a Diagram, not a {type(diagram).__name__}")
        self.diagram = diagram
        self.inputs = {name: _targets(name, given) for name, given in (inputs or {}).items()}
        self.outputs = {name: str(given).strip() for name, given in (outputs or {}).items()}
        self.units = dict(units or {})
        self.label = label or diagram.name
        self.parameters_given = dict(parameters or {})
        if diagram.recorders():
            raise DiagramError(
                f"subsystem {self.label!r} records signals itself "
                f"({', '.join(diagram.recorders())}); record them in the diagram that "
                "contains it, as NAME.block.port"
            )
        ports_in = [self._input_port(name, ends) for name, ends in self.inputs.items()]
        ports_out = [self._output_port(name, end) for name, end in self.outputs.items()]
        super().__init__(inputs=ports_in, outputs=ports_out, feedthrough=True)

    @property
    def members(self) -> int | None:
        return self.diagram.members()

    def parameters(self) -> dict[str, Any]:
        """What rebuilds the subsystem (the inner diagram itself is one of them)."""
        return {
            "diagram": self.diagram,
            "inputs": self.inputs,
            "outputs": self.outputs,
            "units": self.units,
            "label": self.label,
            "parameters": self.parameters_given,
        }

    def output(self, t, state, inputs):  # pragma: no cover - flattened before any run
        raise DiagramError(f"subsystem {self.label!r} runs flattened (blocks.engine.subsystem)")

    def _input_port(self, name: str, ends: tuple[Endpoint, ...]) -> Port:
        """The interface input ``name``, checked against the inner inputs it drives."""
        if not ends:
            raise WiringError(f"subsystem input {name!r} drives no inner input", port=name)
        widths, units = [], []
        for end in ends:
            port = self.diagram.port_of(end, output=False)
            driver = self.diagram.driver(end)
            if driver is not None:
                raise WiringError(
                    f"subsystem input {name!r}: inner input {end} is driven by {driver} "
                    "already (an input is driven by one wire)",
                    block=end.block,
                    port=end.port,
                )
            widths.append(port.width)
            units.append(port.unit)
        if len(set(widths)) > 1:
            listing = ", ".join(f"{e} (width {w})" for e, w in zip(ends, widths, strict=True))
            raise WiringError(
                f"subsystem input {name!r} drives inner inputs of different widths: {listing}",
                port=name,
            )
        unit = self.units.get(name, units[0] if len(set(units)) == 1 else "")
        return Port(name, widths[0], unit)

    def _output_port(self, name: str, end_text: str) -> Port:
        end = Endpoint(*split_last(end_text))
        port = self.diagram.port_of(end, output=True)
        return Port(name, port.width, self.units.get(name, port.unit), port.description)

    def __repr__(self) -> str:
        return (
            f"<Subsystem {self.label!r}: {len(self.diagram.blocks)} blocks, "
            f"inputs {list(self.inputs)}, outputs {list(self.outputs)}>"
        )


def _targets(name: str, given: str | Sequence[str]) -> tuple[Endpoint, ...]:
    texts = [given] if isinstance(given, str) else list(given)
    ends = []
    for text in texts:
        try:
            ends.append(Endpoint(*split_last(str(text))))
        except WiringError as exc:
            raise WiringError(f"subsystem input {name!r}: {exc.message}", port=name) from exc
    seen: set[Endpoint] = set()
    for end in ends:
        if end in seen:
            raise WiringError(f"subsystem input {name!r} lists {end} twice", port=name)
        seen.add(end)
    return tuple(ends)


@dataclass(frozen=True)
class InterfacePort:
    """A port of a subsystem instance and where it is in the flat diagram: the flat inputs
    an interface input drives, or the one flat output an interface output is."""

    name: str
    width: int
    unit: str
    flat: tuple[Endpoint, ...]


@dataclass
class SubsystemNode:
    """One level of a flattened diagram: the top (``path`` ``""``) or a subsystem instance.

    ``diagram`` is the level as written (its subsystems unflattened: a drawing of the
    level shows them as boxes); ``blocks`` the flat names of the blocks written at this
    level (not those inside ``children``); ``connections`` the flat wires written here
    (a wire through a border is the flat wire that replaces it); ``inputs`` and
    ``outputs`` where the instance's interface ports are in the flat diagram.
    """

    path: str
    diagram: Diagram
    subsystem: Subsystem | None = None
    blocks: list[str] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    children: dict[str, SubsystemNode] = field(default_factory=dict)
    inputs: dict[str, InterfacePort] = field(default_factory=dict)
    outputs: dict[str, InterfacePort] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """What the instance is (its component's name), ``""`` for the top."""
        return self.subsystem.label if self.subsystem is not None else ""

    def walk(self) -> Iterator[SubsystemNode]:
        """This level and every level inside it, outermost first."""
        yield self
        for child in self.children.values():
            yield from child.walk()

    def find(self, path: str) -> SubsystemNode | None:
        """The subsystem instance of scoped name ``path`` (relative to this level), or None."""
        node: SubsystemNode | None = self
        for part in path.split(".") if path else ():
            node = node.children.get(part) if node is not None else None
        return node

    def all_blocks(self) -> list[str]:
        """The flat names of every block at this level and inside it."""
        return [name for node in self.walk() for name in node.blocks]

    def owner_of(self, flat_block: str) -> SubsystemNode | None:
        """The level at which the flat block ``flat_block`` is written."""
        for node in self.walk():
            if flat_block in node.blocks:
                return node
        return None


def find_block(diagram: Diagram, name: str) -> Block | None:
    """The block of scoped name ``name``: a block of ``diagram``, a block inside one of its
    subsystems (not flattened yet), or a subsystem instance of a flattened diagram (its
    :class:`Subsystem`, whose ports are the instance's interface); None if there is none."""
    block = diagram.blocks.get(name)
    if block is not None:
        return block
    head, dot, rest = name.partition(".")
    outer = diagram.blocks.get(head)
    if dot and isinstance(outer, Subsystem):
        return find_block(outer.diagram, rest)
    node = diagram.hierarchy.find(name) if diagram.hierarchy is not None else None
    return node.subsystem if node is not None else None


def signal_end(diagram: Diagram, end: Endpoint) -> Endpoint:
    """The output port that the signal ``end`` is in ``diagram``: ``end`` itself, except
    for an interface output of a flattened subsystem instance (``controller.Fa``), which
    is the flat output it maps to."""
    if end.block in diagram.blocks or diagram.hierarchy is None:
        return end
    node = diagram.hierarchy.find(end.block)
    port = node.outputs.get(end.port) if node is not None and node.subsystem else None
    return port.flat[0] if port is not None else end


def input_driver(diagram: Diagram, end: Endpoint) -> Endpoint | None:
    """The output port that drives the input ``end`` of ``diagram`` (None: nothing does):
    its driver, except for an interface input of a flattened subsystem instance
    (``controller.xd``), which is what drives the inner inputs it feeds."""
    if end.block not in diagram.blocks and diagram.hierarchy is not None:
        node = diagram.hierarchy.find(end.block)
        port = node.inputs.get(end.port) if node is not None and node.subsystem else None
        if port is not None:
            return diagram.driver(port.flat[0]) if port.flat else None
    return diagram.driver(end)


def has_subsystems(diagram: Diagram) -> bool:
    """Whether some block of ``diagram`` is a :class:`Subsystem`."""
    return any(isinstance(b, Subsystem) for b in diagram.blocks.values())


def flatten(diagram: Diagram, opened: Callable[[str], bool] | None = None) -> Diagram:
    """``diagram`` with every subsystem replaced by its blocks, named by their path.

    A diagram without subsystems is returned as it is. The flat diagram's ``hierarchy``
    is the :class:`SubsystemNode` of the top level. DiagramError when a flat name is
    taken twice (a block ``c.g`` beside a subsystem ``c`` holding ``g``) or when
    subsystems nest deeper than :data:`MAX_DEPTH`.

    ``opened`` says which subsystem instances (by scoped name) are replaced; the others
    stay :class:`Subsystem` blocks of their scoped name, wired at their interface (what a
    drawing of some levels shows; such a diagram does not run). Default: all of them.
    """
    if not has_subsystems(diagram):
        return diagram
    flat = Diagram(diagram.name, diagram.description)
    flat.hierarchy = _flatten_level(flat, diagram, "", None, 0, opened)
    return flat


def _flatten_level(
    flat: Diagram,
    level: Diagram,
    scope: str,
    subsystem: Subsystem | None,
    depth: int,
    opened: Callable[[str], bool] | None = None,
) -> SubsystemNode:
    if depth > MAX_DEPTH:
        raise DiagramError(
            f"subsystem {scope!r} is nested more than {MAX_DEPTH} subsystems deep, the cap",
            block=scope,
        )
    node = SubsystemNode(scope, level, subsystem)
    for name, block in level.blocks.items():
        full = join(scope, name)
        if isinstance(block, Subsystem) and (opened is None or opened(full)):
            node.children[name] = _flatten_level(
                flat, block.diagram, full, block, depth + 1, opened
            )
            continue
        if full in flat.blocks:
            raise DiagramError(
                f"two blocks are called {full!r} once subsystems are flattened; rename one",
                block=full,
            )
        flat.add(full, block)
        node.blocks.append(full)
    for wire in level.connections:
        source = _flat_source(node, wire.source)
        for target in _flat_targets(node, wire.target):
            flat.connect(source, target)
            node.connections.append(Connection(source, target))
    if subsystem is not None:
        for port in subsystem.input_ports:
            ends = tuple(e for end in subsystem.inputs[port.name] for e in _flat_targets(node, end))
            node.inputs[port.name] = InterfacePort(port.name, port.width, port.unit, ends)
        for port in subsystem.output_ports:
            end = Endpoint(*split_last(subsystem.outputs[port.name]))
            node.outputs[port.name] = InterfacePort(
                port.name, port.width, port.unit, (_flat_source(node, end),)
            )
    return node


def _flat_source(node: SubsystemNode, end: Endpoint) -> Endpoint:
    """The flat output port that the output ``end`` (named at ``node``'s level) is."""
    child = node.children.get(end.block)
    if child is not None:
        return child.outputs[end.port].flat[0]
    head, dot, rest = end.block.partition(".")
    if dot and head in node.children:  # a signal inside a subsystem, recorded from outside
        return _flat_source(node.children[head], Endpoint(rest, end.port))
    return Endpoint(join(node.path, end.block), end.port)


def _flat_targets(node: SubsystemNode, end: Endpoint) -> tuple[Endpoint, ...]:
    """The flat input ports that the input ``end`` (named at ``node``'s level) drives."""
    child = node.children.get(end.block)
    if child is not None:
        return child.inputs[end.port].flat
    return (Endpoint(join(node.path, end.block), end.port),)
