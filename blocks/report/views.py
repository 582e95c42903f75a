"""The drawings of a report page: the diagram's top level, and the inside of each subsystem.

A diagram written flat is one drawing. A diagram with subsystems is drawn at its top level,
each subsystem a box (:func:`~blocks.diagram_file.views.drawn_diagram`), and every subsystem
instance has a drawing of its own inside (:func:`~blocks.diagram_file.views.level_diagram`:
its blocks under their scoped names, its own subsystems boxes, its interface ports
terminals), which the page shows when the subsystem's box is clicked.

Beside each drawing goes what its clicks plot, worked out here rather than by the page's
script, since only the flat diagram knows which recorded signal a drawn port is: an
interface output (``controller.Fa``) is the inner output it maps to, an input terminal
inside a subsystem is the outer output that drives it. A recorded signal is matched to
a drawn port by the flat output port both are (:func:`~blocks.engine.subsystem.signal_end`),
so ``controller.Fa`` and ``controller.adaptive.Fa`` are one signal whichever was recorded.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from blocks.diagram_file.drawing import draw
from blocks.diagram_file.views import InterfaceTerminal, drawn_diagram, level_diagram
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.recorder import Recorder
from blocks.engine.scoped_names import split_signal
from blocks.engine.subsystem import Subsystem, SubsystemNode, signal_end

#: Most subsystem instances drawn inside (each is a drawing in the page); the boxes of those
#: past it do not open, and the page says so.
MAX_VIEWS = 200


@dataclass(frozen=True)
class View:
    """One drawing of the page: the top level (``path`` ``""``) or the inside of the
    subsystem instance ``path``, and what its clicks plot (``data``, read by the script)."""

    path: str
    svg: str
    data: dict[str, Any]


def report_views(diagram: Diagram, signal_names: Sequence[str]) -> tuple[list[View], list[str]]:
    """The drawings of the flat ``diagram`` for a run that recorded ``signal_names``, top
    level first, then every subsystem instance outermost first (up to :data:`MAX_VIEWS`);
    and notes for the page (the instances left undrawn)."""
    hierarchy = diagram.hierarchy
    nodes = [n for n in hierarchy.walk() if n.subsystem is not None] if hierarchy else []
    drawn_nodes, notes = nodes[:MAX_VIEWS], []
    if len(nodes) > MAX_VIEWS:
        notes.append(
            f"{len(nodes)} subsystems: the inside of the first {MAX_VIEWS} is drawn, "
            f"the boxes of the others ({nodes[MAX_VIEWS].path}, ...) do not open"
        )
    opens = {n.path for n in drawn_nodes}
    clicks = _Clicks(diagram, _signals_by_port(diagram, signal_names), opens)
    clicks.rank.update((name, i) for i, name in enumerate(signal_names))
    views = [clicks.view("", None, drawn_diagram(diagram))]
    for node in drawn_nodes:
        parent = node.path.rpartition(".")[0]
        views.append(clicks.view(node.path, parent, level_diagram(diagram, node.path)))
    return views, notes


def _signals_by_port(diagram: Diagram, names: Sequence[str]) -> dict[Endpoint, list[str]]:
    """The recorded signals of each flat output port, in the order of ``names``. A name that
    is no ``block.port`` of the diagram (``recorder2.arm.x``, of a second recorder) is
    matched to no port (it stays a button of its own)."""
    out: dict[Endpoint, list[str]] = {}
    for name in names:
        parts = split_signal(name)
        if parts is None:
            continue
        end = signal_end(diagram, Endpoint(parts[0], parts[1]))
        out.setdefault(end, []).append(name)
    return out


@dataclass
class _Clicks:
    """What the clicks on the drawings of ``diagram`` plot: ``signals`` the recorded signals
    of each flat output port, ``opens`` the subsystem instances drawn inside, ``rank`` the
    order of the signals (as recorded)."""

    diagram: Diagram
    signals: dict[Endpoint, list[str]]
    opens: set[str]
    rank: dict[str, int] = field(default_factory=dict)

    def view(self, path: str, parent: str | None, drawn: Diagram) -> View:
        """The drawing of ``drawn`` (the level ``path`` of the diagram) and what each of its
        boxes and wires plots."""
        diagram, hierarchy = self.diagram, self.diagram.hierarchy
        node = hierarchy.find(path) if hierarchy is not None and path else None
        plots: dict[str, list[str]] = {}
        tinted: list[str] = []
        boxes: dict[str, str] = {}
        for name, block in drawn.blocks.items():
            if isinstance(block, Recorder):
                continue
            ends = [self._source(drawn, Endpoint(name, p.name)) for p in block.output_ports]
            if isinstance(block, InterfaceTerminal) and block.output_side and node is not None:
                ends = [node.outputs[block.port.name].flat[0]]
            plots[name] = self._recorded(ends)
            inside = hierarchy.find(name) if isinstance(block, Subsystem) and hierarchy else None
            if inside is not None and name in self.opens:
                boxes[name] = "subsystem"
            elif isinstance(block, InterfaceTerminal):
                boxes[name] = "output" if block.output_side else "input"
            if plots[name] or self._records_inside(inside):
                tinted.append(name)
        wires = {
            str(w.source): self._recorded([self._source(drawn, w.source)])
            for w in drawn.connections
            if w.source.block in plots and w.target.block in plots
        }
        data = {
            "title": node.path if node is not None else diagram.name,
            "label": node.label if node is not None else "",
            "parent": parent,
            "plots": plots,
            "wires": wires,
            "tinted": tinted,
            "boxes": boxes,
        }
        return View(path, draw(drawn).svg, data)

    def _recorded(self, ends: Sequence[Endpoint | None]) -> list[str]:
        """The recorded signals of the flat output ports ``ends``, in the order recorded."""
        found = {name for end in ends if end is not None for name in self.signals.get(end, ())}
        return sorted(found, key=self.rank.__getitem__)

    def _source(self, drawn: Diagram, end: Endpoint) -> Endpoint | None:
        """The flat output port of the diagram that the output ``end`` of a drawing is: a
        subsystem box's port is the inner output it maps to, an input terminal's the output
        that drives the inputs it feeds inside (None where nothing does)."""
        block = drawn.blocks[end.block]
        hierarchy = self.diagram.hierarchy
        if isinstance(block, InterfaceTerminal):
            node = hierarchy.find(block.of) if hierarchy is not None else None
            port = node.inputs.get(block.port.name) if node is not None else None
            return self.diagram.driver(port.flat[0]) if port is not None and port.flat else None
        return signal_end(self.diagram, end)

    def _records_inside(self, node: SubsystemNode | None) -> bool:
        """Whether a signal of a block inside the subsystem instance ``node`` is recorded."""
        if node is None:
            return False
        inside = set(node.all_blocks())
        return any(end.block in inside for end in self.signals)
