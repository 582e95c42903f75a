"""Which block parameters a generated program (an FMU, standalone C) takes as its own.

The generated C reads its constants from a table and its initial states from
another (:mod:`blocks.engine.trace.c_source`). A parameter can be a parameter
of the program when the traced program uses its value as it is: then setting
it writes the table entries that hold it, and the program computes what the
block would with that value.

That is found by experiment, one parameter at a time: the block is built again
with the parameter changed to values of its own (each component a different
one), the group traced again, and the two programs compared. The parameter is
bound when the programs have the same structure and every constant or initial
state that changed holds one of the new values exactly. Otherwise it stays at
its value in the diagram, and the reason is kept: its value shapes the program
(a sample time, a width, a branch), or the block uses it through a derived
value (a filter's discretized matrices come from M, B, K through
python-control), or it is not a number.

Both traces keep equal constants apart (``merge_constants=False``), so that
two parameters of equal value are not taken for one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from blocks.codegen.group import Group
from blocks.engine.block import Block
from blocks.engine.members import Members
from blocks.engine.trace.diagram_trace import DiagramTrace, trace_diagram
from blocks.engine.trace.lines import ConstantTable
from blocks.engine.trace.structure import same_structure

#: Where a bound parameter component is written: the constant table or the initial state.
CONSTANT, STATE = "C", "X"


@dataclass
class BoundParameter:
    """One scalar component of a block parameter that the program takes as a parameter.

    ``targets`` are (``"C"``, constant index) and (``"X"``, flat state index)
    entries that hold it; ``index`` is 0 for a scalar, else the 1-based
    component (row-major for a matrix, ``shape`` then its shape).
    """

    block: str
    name: str
    index: int
    shape: tuple[int, ...]
    value: float
    targets: list[tuple[str, int]] = field(default_factory=list)

    @property
    def item(self) -> str:
        """``ke``, ``X0[2]`` or ``Kp[1,2]``."""
        if not self.shape:
            return self.name
        if len(self.shape) == 1:
            return f"{self.name}[{self.index}]"
        row, col = divmod(self.index - 1, self.shape[1])
        return f"{self.name}[{row + 1},{col + 1}]"


@dataclass
class Binding:
    """The traced program of a group and how its parameters map onto it."""

    trace: DiagramTrace
    constants: ConstantTable
    bound: list[BoundParameter]
    fixed: dict[tuple[str, str], str]  # (block, parameter) -> why it stays at its value


def trace_group(group: Group) -> DiagramTrace:
    """The traced programs of the group's sub-diagram, equal constants kept apart."""
    return trace_diagram(group.sub, group.base_step, merge_constants=False)


def bind_parameters(group: Group) -> Binding:
    """Trace the group and find which of its blocks' parameters the program can set."""
    trace = trace_group(group)
    constants = ConstantTable.of(trace)
    bound: list[BoundParameter] = []
    fixed: dict[tuple[str, str], str] = {}
    names = list(group.sub.blocks)
    for name in group.names:
        block = group.sub.blocks[name]
        for key, value in block.parameters().items():
            components = _components(value)
            if components is None:
                fixed[(name, key)] = "not a number or an array of numbers"
                continue
            flat, shape = components
            found = _bind(group, trace, constants, names, name, block, key, flat, shape)
            if isinstance(found, str):
                fixed[(name, key)] = found
            else:
                bound += found
    return Binding(trace, constants, bound, fixed)


def _components(value: Any) -> tuple[list[float], tuple[int, ...]] | None:
    """The float components of a parameter value and its shape, or None."""
    if isinstance(value, (Members, bool, np.bool_, str)) or value is None:
        return None
    if isinstance(value, (int, np.integer)):
        return None  # counts and widths: structure, not values
    if isinstance(value, (float, np.floating)):
        return [float(value)], ()
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    if array.ndim not in (1, 2) or array.size == 0 or array.size > 64:
        return None
    return [float(v) for v in array.ravel()], tuple(array.shape)


def _probe_values(flat: list[float]) -> list[float]:
    """New values, one per component, unlike each other and the old ones."""
    return [v + (1.0 + abs(v)) * (0.0123 + 0.0071 * i) for i, v in enumerate(flat)]


def _bind(
    group: Group,
    trace: DiagramTrace,
    constants: ConstantTable,
    names: list[str],
    name: str,
    block: Block,
    key: str,
    flat: list[float],
    shape: tuple[int, ...],
) -> list[BoundParameter] | str:
    if not all(math.isfinite(v) for v in flat):
        return "not finite"
    probe = _probe_values(flat)
    value: Any = probe[0] if not shape else np.reshape(probe, shape).tolist()
    original = block.parameters()
    if isinstance(original[key], tuple):
        value = tuple(value) if len(shape) == 1 else tuple(tuple(r) for r in value)
    try:
        changed = type(block)(**{**original, key: value})
    except Exception as exc:  # the block refuses the probe value: keep the parameter fixed
        return f"the block does not take other values of it here ({type(exc).__name__})"
    if changed.sample_time != block.sample_time or _ports(changed) != _ports(block):
        return "it sets the sample time or the ports"
    group.sub.blocks[name] = changed
    try:
        probed = trace_group(group)
    except Exception as exc:  # a probe value the traced math cannot take
        return f"the traced program does not take other values of it ({type(exc).__name__})"
    finally:
        group.sub.blocks[name] = block
    if not same_structure(trace, probed):
        return "its value shapes the program (a branch or a size depends on it)"
    where: dict[int, list[tuple[str, int]]] = {}
    for (p, i), slot in constants.names.items():
        old = trace.programs[p].program.nodes[i].attr
        new = probed.programs[p].program.nodes[i].attr
        if _same(old, new):
            continue
        j = _component_of(float(new), float(old), probe, flat)
        if j is None:
            return "the block uses it through a derived value"
        where.setdefault(j, []).append((CONSTANT, int(slot[1:])))
    for (p, i), (table, k) in constants.array_names.items():  # a table's entries, one by one
        old = np.ravel(trace.programs[p].program.nodes[i].attr)
        new = np.ravel(probed.programs[p].program.nodes[i].attr)
        start = constants.array_offset(table, k)
        for e in np.flatnonzero((old != new) & ~(np.isnan(old) & np.isnan(new))):
            j = _component_of(float(new[e]), float(old[e]), probe, flat)
            if j is None:
                return "the block uses it through a derived value"
            where.setdefault(j, []).append((CONSTANT, start + int(e)))
    offset = trace.state_offset[names.index(name)]
    for i, (old, new) in enumerate(
        zip(block.initial_state(), changed.initial_state(), strict=True)
    ):
        if _same(float(old), float(new)):
            continue
        j = _component_of(float(new), float(old), probe, flat)
        if j is None:
            return "the initial state is derived from it"
        where.setdefault(j, []).append((STATE, offset + i))
    if not where:
        return "the traced program does not use it"
    return [
        BoundParameter(name, key, j + 1 if shape else 0, shape, flat[j], where.get(j, []))
        for j in range(len(flat))
    ]


def _component_of(new: float, old: float, probe: list[float], flat: list[float]) -> int | None:
    for j, (p, v) in enumerate(zip(probe, flat, strict=True)):
        if new == p and old == v:
            return j
    return None


def _same(a: Any, b: Any) -> bool:
    return float(a) == float(b) or (math.isnan(float(a)) and math.isnan(float(b)))


def _ports(block: Block) -> tuple:
    return (
        tuple((p.name, p.width) for p in block.input_ports),
        tuple((p.name, p.width) for p in block.output_ports),
    )
