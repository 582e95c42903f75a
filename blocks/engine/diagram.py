"""A diagram: named blocks and the connections between their ports.

The diagram is structure only (Drake's split of structure and values): it
checks each connection where it is made (ports exist, widths agree, no input
is driven twice) and leaves time, states and signals to the simulator.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.engine.block import Block, Port
from blocks.engine.recorder import Recorder
from blocks.engine.scoped_names import is_scoped_name, split_last
from blocks.errors import DiagramError, UnconnectedInputsError, WiringError


@dataclass(frozen=True)
class Endpoint:
    """One side of a connection: ``block.port``."""

    block: str
    port: str

    def __str__(self) -> str:
        return f"{self.block}.{self.port}"


@dataclass(frozen=True)
class Connection:
    """A wire from an output port to an input port."""

    source: Endpoint
    target: Endpoint

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


def parse_endpoint(text: str) -> Endpoint:
    """``"block.port"`` as an :class:`Endpoint`, the block's name scoped or not
    (``controller.impedance.xa``: the last dot ends the block's name,
    :mod:`blocks.engine.scoped_names`); DiagramError when it has another shape."""
    return Endpoint(*split_last(text))


class Diagram:
    """Named blocks wired output-to-input.

    >>> from blocks.library import Constant, Gain
    >>> d = Diagram("double")
    >>> d.add("c", Constant(2.0))
    ... # doctest: +ELLIPSIS
    <...>
    >>> d.add("g", Gain(3.0))
    ... # doctest: +ELLIPSIS
    <...>
    >>> d.connect("c.y", "g.u")
    >>> d.record("g.y")
    """

    def __init__(self, name: str = "diagram", description: str = "") -> None:
        self.name = name
        self.description = description
        self.blocks: dict[str, Block] = {}
        self.connections: list[Connection] = []
        self._drivers: dict[Endpoint, Endpoint] = {}
        #: The levels of subsystems this flat diagram was made of (None: written flat);
        #: see :func:`blocks.engine.subsystem.flatten`.
        self.hierarchy: Any = None

    # -- building -----------------------------------------------------------------------------

    def add(self, name: str, block: Block) -> Block:
        """Add ``block`` under ``name``, unique in the diagram; returns it.

        A name is an identifier, or identifiers joined by dots: the scoped name of a
        block of a flattened subsystem (``controller.impedance``).
        """
        if not is_scoped_name(name):
            raise DiagramError(f"block name {name!r} is not an identifier", block=str(name))
        if name in self.blocks:
            raise DiagramError(f"there is already a block called {name!r}", block=name)
        if not isinstance(block, Block):
            raise DiagramError(
                f"block {name!r} is a {type(block).__name__}, not a Block", block=name
            )
        self.blocks[name] = block
        return block

    def connect(self, source: str | Endpoint, target: str | Endpoint) -> None:
        """Wire output ``source`` ("block.port") to input ``target``; checks ports and widths."""
        src = source if isinstance(source, Endpoint) else parse_endpoint(source)
        dst = target if isinstance(target, Endpoint) else parse_endpoint(target)
        self._wire(src, dst)

    def _wire(self, src: Endpoint, dst: Endpoint, *, inside: bool = False) -> None:
        """Connect; ``inside``: the source may be inside a subsystem (a recorded signal)."""
        if inside:
            from blocks.engine.subsystem import signal_end

            src = signal_end(self, src)
        src_port = self.port_of(src, output=True, inside=inside)
        dst_port = self.port_of(dst, output=False)
        if src_port.width != dst_port.width:
            raise WiringError(
                f"cannot connect {src} (width {src_port.width}) to {dst} "
                f"(width {dst_port.width}): widths differ",
                block=dst.block,
                port=dst.port,
            )
        if dst in self._drivers:
            raise WiringError(
                f"input {dst} is driven twice: by {self._drivers[dst]} and by {src}",
                block=dst.block,
                port=dst.port,
            )
        self._drivers[dst] = src
        self.connections.append(Connection(src, dst))

    def without_recorders(self) -> Diagram:
        """A copy of this diagram without its recorders: the same block objects, the wires
        between them, the same ``hierarchy`` (so that a subsystem's output, ``controller.Fa``,
        can be recorded in it)."""
        copy = Diagram(self.name, self.description)
        for name, block in self.blocks.items():
            if not isinstance(block, Recorder):
                copy.add(name, block)
        for wire in self.connections:
            if wire.source.block in copy.blocks and wire.target.block in copy.blocks:
                copy.connect(wire.source, wire.target)
        copy.hierarchy = self.hierarchy
        return copy

    def record(
        self, *signals: str, recorder: str = "recorder", period: float | None = None
    ) -> None:
        """Log the output ports ``signals`` ("block.port") with the recorder block ``recorder``.

        The recorder is created on first use, at the base rate unless ``period`` (s)
        is given; later calls add signals to it. A signal may be inside a subsystem
        (``controller.impedance.xa``): the results name it so.
        """
        existing = self.blocks.get(recorder)
        if existing is not None and not isinstance(existing, Recorder):
            raise DiagramError(f"block {recorder!r} is not a recorder", block=recorder)
        old_signals = list(existing.signals) if existing else []
        old_period = existing.dt if existing else period
        new = [s for s in signals if s not in old_signals]
        endpoints = [parse_endpoint(s) for s in new]
        ports = [self.port_of(e, output=True, inside=True) for e in endpoints]
        if existing is not None:
            old_widths = [p.width for p in existing.input_ports]
            self._remove(recorder)
        else:
            old_widths = []
        rec = Recorder(
            signals=old_signals + [str(e) for e in endpoints],
            widths=old_widths + [p.width for p in ports],
            dt=period if period is not None else old_period,
        )
        self.add(recorder, rec)
        for signal, port in zip(rec.signals, rec.input_ports, strict=True):
            self._wire(parse_endpoint(signal), Endpoint(recorder, port.name), inside=True)

    def _remove(self, name: str) -> None:
        del self.blocks[name]
        self.connections = [
            c for c in self.connections if c.source.block != name and c.target.block != name
        ]
        self._drivers = {
            d: s for d, s in self._drivers.items() if d.block != name and s.block != name
        }

    # -- queries ------------------------------------------------------------------------------

    def block(self, name: str) -> Block:
        """The block called ``name``; DiagramError naming the blocks there are otherwise."""
        if name not in self.blocks:
            known = ", ".join(self.blocks) or "(none)"
            raise DiagramError(f"no block called {name!r}; blocks are {known}", block=name)
        return self.blocks[name]

    def driver(self, target: Endpoint) -> Endpoint | None:
        """The output port that drives input ``target``, or None if it is unconnected."""
        return self._drivers.get(target)

    def unconnected_inputs(self) -> Iterator[Endpoint]:
        """Every input port that no connection drives."""
        for name, block in self.blocks.items():
            for port in block.input_ports:
                end = Endpoint(name, port.name)
                if end not in self._drivers:
                    yield end

    def unconnected_message(self, end: Endpoint) -> str:
        """What to say of the unconnected input ``end``."""
        width = self.port_of(end, output=False).width
        return f"input {end} (width {width}) is not connected"

    def check(self) -> None:
        """Raise UnconnectedInputsError naming every unconnected input, one per line
        (of the flat diagram: an input inside a subsystem by its scoped name)."""
        from blocks.engine.subsystem import flatten  # the subsystems' module builds on this one

        flat = flatten(self)
        ends = list(flat.unconnected_inputs())
        if ends:
            raise UnconnectedInputsError(
                "\n".join(flat.unconnected_message(end) for end in ends),
                inputs=[(end.block, end.port) for end in ends],
            )

    def recorders(self) -> dict[str, Recorder]:
        """The recorder blocks of the diagram, by name."""
        return {n: b for n, b in self.blocks.items() if isinstance(b, Recorder)}

    def members(self) -> int | None:
        """The member count of the blocks' parameters (None when all are shared)."""
        counts = {b.members for b in self.blocks.values() if b.members is not None}
        if len(counts) > 1:
            raise DiagramError(f"blocks disagree on the number of members: {sorted(counts)}")
        return counts.pop() if counts else None

    def fingerprint(self) -> str:
        """A SHA-256 of the diagram's structure and parameters, for results metadata."""
        description = {
            "name": self.name,
            "blocks": {
                name: {
                    "type": b.type_name or type(b).__name__,
                    "parameters": jsonable(b.parameters()),
                }
                for name, b in self.blocks.items()
            },
            "connections": [str(c) for c in self.connections],
        }
        text = json.dumps(description, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()

    def port_of(self, end: Endpoint, *, output: bool, inside: bool = False) -> Port:
        """The port ``end`` names; WiringError naming what is there otherwise.

        ``inside``: ``end`` may name a port of a block inside a subsystem of this diagram
        by its scoped name (a recorded signal); wires join the subsystems' own ports.
        """
        block = self.blocks.get(end.block)
        if block is None and inside:
            from blocks.engine.subsystem import find_block  # it builds on this module

            block = find_block(self, end.block)
        if block is None:
            known = ", ".join(self.blocks) or "(none)"
            raise WiringError(
                f"no block called {end.block!r}; blocks are {known}", block=end.block, port=end.port
            )
        try:
            return block.output_port(end.port) if output else block.input_port(end.port)
        except DiagramError as exc:
            raise WiringError(
                f"block {end.block!r}: {exc.message}", block=end.block, port=end.port
            ) from exc

    def _repr_svg_(self) -> str:
        """The SVG drawing of the diagram (boxes and wires), so Jupyter shows it as a picture.

        The drawing lives in the YAML front end (:func:`blocks.diagram_file.drawing.diagram_svg`,
        the one ``blocks show`` writes); it is imported here, when asked for, so
        that the engine does not load the front end.
        """
        from blocks.diagram_file.drawing import diagram_svg

        return diagram_svg(self)

    def __repr__(self) -> str:
        n_blocks, n_wires = len(self.blocks), len(self.connections)
        return f"<Diagram {self.name!r}: {n_blocks} blocks, {n_wires} connections>"


def jsonable(value: Any) -> Any:
    """``value`` as JSON-ready data: containers recursed, numpy values unwrapped, others repr'd."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)
