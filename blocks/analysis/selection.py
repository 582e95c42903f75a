"""What part of a diagram is linearized: one block, or a group of blocks, and its boundary.

A *selection* is a list of flat block names (a subsystem maps to its blocks).
Around it:

* its **inputs** are its input ports driven from outside the selection, one
  input per port (a signal read by two ports of the group is two inputs: a
  column each), named ``block.port[i]``;
* its **outputs** are, for a single block, all its output ports; for a group,
  the ports that a block outside the group reads (recorders aside), or every
  output port of the group when none leaves it (the group is the whole loop);
* its **states** are the block states that the linearization keeps: every
  component of a discrete block, the continuous components of a continuous one
  (its discrete modes, such as a contact flag, are held: they change only at
  events);
* its **kind**: ``discrete`` at the one sample time its sampled or stateful
  blocks share (a block without a sample time that has a state runs every base
  step), ``continuous`` when its stateful blocks are continuous, ``static``
  when no block has a state or a sample time (a gain, a lookup table). A group
  that mixes rates, or continuous and sampled blocks, is refused naming two of
  them.

Nothing here runs a block; :mod:`blocks.analysis.selection_trace` traces it.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Sequence
from dataclasses import dataclass

from blocks.analysis.errors import LinearizationError
from blocks.engine.diagram import Endpoint
from blocks.engine.recorder import Recorder
from blocks.engine.simulator import Simulator
from blocks.engine.trace.diagram_trace import Layout, traceable

#: ``block.port``, ``block.port[i]``, ``block.state`` or ``block.state[i]``.
_NAME = re.compile(r"^\s*([A-Za-z_][\w.]*?)\.([A-Za-z_]\w*)\s*(?:\[\s*(\d+)\s*\])?\s*$")


@dataclass(frozen=True)
class PortRef:
    """One port of a block of the selection: its name, width and first flat value index.

    For an input, ``value_offset`` is where its driver's components start (the
    driver ``source``, ``block.port``); for an output, its own.
    """

    block: str
    port: str
    width: int
    value_offset: int
    source: str = ""

    @property
    def label(self) -> str:
        """``block.port``."""
        return f"{self.block}.{self.port}"

    def component_names(self, single: str | None = None) -> list[str]:
        """``block.port[i]`` per component (``port[i]`` when ``single`` names the only block)."""
        stem = self.port if single == self.block else self.label
        return [stem] if self.width == 1 else [f"{stem}[{i}]" for i in range(self.width)]


@dataclass(frozen=True)
class Selection:
    """A block or group of blocks of a simulator's diagram, ready to be traced.

    ``names`` are in schedule order; ``states`` the flat state indices kept (see
    the module docstring), named ``state_names``; ``period_ticks`` and
    ``offset_ticks`` the rate of a discrete selection (1 and 0 otherwise);
    ``dt`` its sample time in s (0 for continuous and static).
    """

    label: str
    names: tuple[str, ...]
    inputs: tuple[PortRef, ...]
    outputs: tuple[PortRef, ...]
    states: tuple[int, ...]
    state_names: tuple[str, ...]
    kind: str
    period_ticks: int
    offset_ticks: int
    dt: float
    state_offset: tuple[int, ...]

    @property
    def single(self) -> str | None:
        """The block's name when the selection is one block, else None."""
        return self.names[0] if len(self.names) == 1 else None

    @property
    def input_names(self) -> list[str]:
        """One name per input component."""
        return [n for p in self.inputs for n in p.component_names(self.single)]

    @property
    def output_names(self) -> list[str]:
        """One name per output component."""
        return [n for p in self.outputs for n in p.component_names(self.single)]

    @property
    def input_count(self) -> int:
        """Components of all inputs."""
        return sum(p.width for p in self.inputs)

    def hits_at(self, k: int) -> bool:
        """Whether the selection's sampled blocks hit at tick ``k`` (always, unless discrete)."""
        if self.kind != "discrete":
            return True
        return k >= self.offset_ticks and (k - self.offset_ticks) % self.period_ticks == 0

    # -- names of the operating point ------------------------------------------------------------

    def state_index(self, text: str) -> list[int]:
        """The positions in :attr:`states` that ``block.state`` / ``block.state[i]`` names."""
        block, what, index = _split(text, "a state is written block.state or block.state[i]")
        if what != "state":
            raise LinearizationError(
                f"{text!r}: a state is written block.state or block.state[i]", block=block
            )
        self._member(block, text)
        mine = [i for i, n in enumerate(self.state_names) if n.startswith(f"{block}.state[")]
        if not mine:
            raise LinearizationError(
                f"{text!r}: block {block!r} has no state that the linearization keeps",
                block=block,
            )
        if index is None:
            return mine
        wanted = f"{block}.state[{index}]"
        if wanted not in self.state_names:
            raise LinearizationError(
                f"{text!r}: block {block!r} has the states "
                f"{', '.join(self.state_names[i] for i in mine)}",
                block=block,
            )
        return [self.state_names.index(wanted)]

    def input_index(self, text: str) -> list[int]:
        """The input components that ``block.port`` / ``block.port[i]`` (an input port) names."""
        return _port_components(self, text, self.inputs, "input")

    def output_index(self, text: str, sim: Simulator) -> tuple[PortRef, list[int]]:
        """The output port of a selection block that ``text`` names, and its components."""
        block, port, index = _split(text, "an output is written block.port or block.port[i]")
        self._member(block, text)
        ref = _output_ref(sim, block, port, Layout.of(sim.plan).value_offset)
        return ref, _components(text, ref, index)

    def _member(self, block: str, text: str) -> None:
        if block not in self.names:
            raise LinearizationError(
                f"{text!r}: block {block!r} is not in the selection ({', '.join(self.names)})",
                block=block,
            )


def select(sim: Simulator, names: Sequence[str], label: str | None = None) -> Selection:
    """The :class:`Selection` of the blocks ``names`` of ``sim``'s diagram.

    LinearizationError for a name that is no block (with the close ones), a
    block given twice, a recorder, a block that cannot be traced (it runs code
    the engine cannot see into, or keeps its state outside the run), and for a
    group that mixes rates.
    """
    diagram = sim.diagram
    if not names:
        raise LinearizationError("no block to linearize: give one block, or --blocks a,b,c")
    seen: set[str] = set()
    for name in names:
        if name not in diagram.blocks:
            close = difflib.get_close_matches(name, list(diagram.blocks), n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise LinearizationError(
                f"no block called {name!r} in diagram {diagram.name!r}{hint}", block=name
            )
        if name in seen:
            raise LinearizationError(f"block {name!r} is named twice", block=name)
        seen.add(name)
        block = diagram.blocks[name]
        if isinstance(block, Recorder):
            raise LinearizationError(f"{name!r} is a recorder, not a block to linearize")
        why = traceable(block)
        if why is not None:
            raise LinearizationError(
                f"block {name!r} ({block.type_name or type(block).__name__}) cannot be "
                f"linearized: {why}; its equations are not available to differentiate",
                block=name,
            )
    order = tuple(n for n in sim.plan.order if n in seen)
    layout = Layout.of(sim.plan)
    value_offset, state_offset = layout.value_offset, tuple(layout.state_offset)
    kind, period, offset = _rate(sim, order)
    inputs = []
    for name in order:
        slot = sim.plan.slots[name]
        for port, driver in zip(slot.block.input_ports, slot.inputs, strict=True):
            source = diagram.driver(Endpoint(name, port.name))
            if source is not None and source.block in seen:
                continue
            inputs.append(
                PortRef(name, port.name, port.width, value_offset[driver], str(source or ""))
            )
    outputs = _outputs(sim, order, value_offset)
    states, state_names = [], []
    for name in order:
        slot = sim.plan.slots[name]
        block = slot.block
        kept = block.continuous_states if kind == "continuous" else len(block.initial_state())
        for i in range(kept):
            states.append(state_offset[slot.index] + i)
            state_names.append(f"{name}.state[{i}]")
    return Selection(
        label=label or ",".join(names),
        names=order,
        inputs=tuple(inputs),
        outputs=tuple(outputs),
        states=tuple(states),
        state_names=tuple(state_names),
        kind=kind,
        period_ticks=period,
        offset_ticks=offset,
        dt=period * sim.base_step if kind == "discrete" else 0.0,
        state_offset=state_offset,
    )


def _rate(sim: Simulator, order: tuple[str, ...]) -> tuple[str, int, int]:
    """(kind, period, offset in ticks) of the blocks ``order``; refuses mixed rates."""
    continuous = [n for n in order if sim.plan.slots[n].block.continuous_states > 0]
    sampled = []
    for name in order:
        block = sim.plan.slots[name].block
        if block.continuous_states > 0:
            continue
        if block.sample_time is not None or block.has_state:
            sampled.append(name)
    if continuous and sampled:
        raise LinearizationError(
            f"the selection mixes continuous blocks ({continuous[0]!r}) and sampled ones "
            f"({sampled[0]!r}); linearize each part on its own, or the whole loop with "
            "--closed-loop",
            block=sampled[0],
        )
    if continuous:
        return "continuous", 1, 0
    if not sampled:
        return "static", 1, 0
    first = sim.plan.slots[sampled[0]]
    for name in sampled[1:]:
        slot = sim.plan.slots[name]
        if (slot.period, slot.offset) != (first.period, first.offset):
            raise LinearizationError(
                "the blocks of a selection must share one sample time: "
                f"{_rate_text(sim, first)} for {first.name!r}, {_rate_text(sim, slot)} for "
                f"{name!r}; linearize each rate on its own, or the whole loop with --closed-loop",
                block=name,
            )
    return "discrete", first.period, first.offset


def _rate_text(sim: Simulator, slot) -> str:
    text = f"every {slot.period * sim.base_step:g} s"
    return text + (f" (offset {slot.offset * sim.base_step:g} s)" if slot.offset else "")


def _outputs(sim: Simulator, order: tuple[str, ...], value_offset: list[int]) -> list[PortRef]:
    diagram = sim.diagram
    inside = set(order)
    every, leaving = [], []
    read_outside = set()
    for name, block in diagram.blocks.items():
        if name in inside or isinstance(block, Recorder):
            continue
        for port in block.input_ports:
            source = diagram.driver(Endpoint(name, port.name))
            if source is not None and source.block in inside:
                read_outside.add((source.block, source.port))
    for name in order:
        slot = sim.plan.slots[name]
        for port, index in zip(slot.block.output_ports, slot.outputs, strict=True):
            ref = PortRef(name, port.name, port.width, value_offset[index])
            every.append(ref)
            if (name, port.name) in read_outside:
                leaving.append(ref)
    return every if len(order) == 1 or not leaving else leaving


def _output_ref(sim: Simulator, block: str, port: str, value_offset: list[int]) -> PortRef:
    slot = sim.plan.slots[block]
    for p, index in zip(slot.block.output_ports, slot.outputs, strict=True):
        if p.name == port:
            return PortRef(block, port, p.width, value_offset[index])
    names = ", ".join(p.name for p in slot.block.output_ports) or "none"
    raise LinearizationError(
        f"{block}.{port}: block {block!r} has no output port {port!r} (its outputs: {names})",
        block=block,
        port=port,
    )


def _split(text: str, how: str) -> tuple[str, str, int | None]:
    match = _NAME.match(text)
    if not match:
        raise LinearizationError(f"{text!r}: {how}")
    block, what, index = match.groups()
    return block, what, None if index is None else int(index)


def _components(text: str, ref: PortRef, index: int | None) -> list[int]:
    if index is None:
        return list(range(ref.width))
    if index >= ref.width:
        raise LinearizationError(
            f"{text!r}: {ref.label} has width {ref.width}", block=ref.block, port=ref.port
        )
    return [index]


def _port_components(
    selection: Selection, text: str, ports: tuple[PortRef, ...], kind: str
) -> list[int]:
    block, port, index = _split(text, f"an {kind} is written block.port or block.port[i]")
    selection._member(block, text)
    start = 0
    for ref in ports:
        if (ref.block, ref.port) == (block, port):
            return [start + i for i in _components(text, ref, index)]
        start += ref.width
    known = ", ".join(r.label for r in ports) or "none"
    raise LinearizationError(
        f"{text!r} is not an {kind} of the selection (its {kind}s, the ports driven from "
        f"outside it: {known})",
        block=block,
        port=port,
    )
