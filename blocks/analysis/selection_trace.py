"""The traced program of a selection of blocks, and its exact derivatives at a point.

The selection's blocks run once on traced values, as at a tick of the engine:
every block's ``output`` in schedule order, then each stateful block's
``update`` (discrete) or ``derivatives`` (continuous). Its leaves are those of
the engine's tick programs (``time``, ``state`` by flat state index, ``held``
by flat value index, for a signal read before its block computed it), plus one
``arg`` leaf per input component: the inputs driven from outside the
selection. The program is differentiated by the engine's forward mode
(:func:`blocks.engine.trace.jacobian.differentiate`): one pass gives the values
f(x, u) and y(x, u) and their exact Jacobians A, B, C, D. Trim evaluates the same
program, so a linearization and its operating point come from one path.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.analysis.errors import LinearizationError
from blocks.analysis.operating_point import OperatingPoint
from blocks.analysis.selection import Selection
from blocks.engine.simulator import Simulator
from blocks.engine.trace.diagram_trace import Layout, node_of
from blocks.engine.trace.ir import Program
from blocks.engine.trace.jacobian import JacobianError, Seeds, differentiate
from blocks.engine.trace.tracer import Recording, TracingError


@dataclass
class SelectionProgram:
    """The traced program of a selection: the nodes of f (x⁺ or ẋ) and of y."""

    selection: Selection
    program: Program
    next_nodes: list[int]  # x⁺ (discrete) or dx/dt (continuous), one per kept state
    output_nodes: list[int]  # one per output component
    block_names: list[str]
    computed: dict[int, int]  # flat value index -> node, every output the selection computes


@dataclass
class Evaluation:
    """f and y at a point, and their Jacobians in the kept states x and the inputs u.

    ``extra`` and ``extra_rows`` are the values and Jacobian rows ([x, u]
    columns) of the further nodes asked for.
    """

    f: np.ndarray
    y: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    extra: np.ndarray
    extra_rows: np.ndarray


def trace_selection(sim: Simulator, selection: Selection) -> SelectionProgram:
    """Trace ``selection``; LinearizationError names a block that fails on traced values."""
    plan = sim.plan
    diagram = plan.diagram
    layout = Layout.of(plan)
    rec = Recording()
    t = rec.leaf("time", None)
    current: dict[int, Any] = {}
    inputs: dict[tuple[str, str], tuple] = {}
    k = 0
    for ref in selection.inputs:
        inputs[(ref.block, ref.port)] = tuple(rec.leaf("arg", k + i) for i in range(ref.width))
        k += ref.width

    def value(j: int) -> Any:
        if j not in current:
            current[j] = rec.leaf("held", j)
        return current[j]

    def inputs_of(name: str) -> tuple:
        ports = diagram.blocks[name].input_ports
        comps = layout.input_components(name)
        return tuple(
            inputs[(name, p.name)] if (name, p.name) in inputs else tuple(value(j) for j in c)
            for p, c in zip(ports, comps, strict=True)
        )

    def state_of(name: str) -> tuple:
        index = plan.slots[name].index
        n = len(diagram.blocks[name].initial_state())
        return tuple(rec.leaf("state", layout.state_offset[index] + i) for i in range(n))

    for name in selection.names:
        block = diagram.blocks[name]
        if not block.output_ports or getattr(block, "external", False):
            continue
        rec.block, rec.stage = plan.slots[name].index, "output"
        out = _call(block, name, "output", t, state_of(name), inputs_of(name))
        ports = layout.output_components(name)
        for port, comps, values in zip(block.output_ports, ports, out, strict=True):
            if len(values) != port.width:
                raise LinearizationError(
                    f"block {name!r}: output {port.name} has {len(values)} components, not "
                    f"{port.width}",
                    block=name,
                )
            current.update(zip(comps, values, strict=True))
    produced = set(current)
    next_nodes: list[int] = []
    for name in selection.names:
        block = diagram.blocks[name]
        n_state = len(block.initial_state())
        if not n_state:
            continue
        rec.block = plan.slots[name].index
        if selection.kind == "continuous":
            if not block.continuous_states:
                continue
            rec.stage = "derivatives"
            new = tuple(_call(block, name, "derivatives", t, state_of(name), inputs_of(name)))
            wanted = block.continuous_states
        else:
            rec.stage = "update"
            new = tuple(_call(block, name, "update", t, state_of(name), inputs_of(name)))
            wanted = n_state
        if len(new) != wanted:
            raise LinearizationError(
                f"block {name!r}: {rec.stage}() returned {len(new)} values, not {wanted}",
                block=name,
            )
        next_nodes += [node_of(rec, v) for v in new]
    output_nodes = [
        node_of(rec, value(ref.value_offset + i))
        for ref in selection.outputs
        for i in range(ref.width)
    ]
    computed = {j: node_of(rec, v) for j, v in current.items() if j in produced}
    return SelectionProgram(
        selection, rec.program, next_nodes, output_nodes, list(diagram.blocks), computed
    )


def evaluate(
    traced: SelectionProgram,
    t: float,
    states: Sequence[float],
    held: Sequence[float],
    u: Sequence[float],
    extra: Sequence[int] = (),
) -> Evaluation:
    """f, y and A, B, C, D at time ``t`` (s), flat ``states`` and ``held`` values, inputs ``u``,
    and the values and rows of the nodes ``extra``.

    LinearizationError where an op has no derivative rule or is not
    differentiable at this point (the message names the block).
    """
    selection = traced.selection
    n = len(selection.states)
    m = selection.input_count
    nodes = traced.next_nodes + traced.output_nodes + list(extra)
    try:
        ev = differentiate(
            traced.program,
            nodes,
            Seeds(states=selection.states, args=tuple(range(m))),
            t=t,
            states=[float(s) for s in states],
            held=[float(h) for h in held],
            args=[float(v) for v in u],
            block_names=traced.block_names,
        )
    except JacobianError as exc:
        raise LinearizationError(f"{selection.label} cannot be linearized here: {exc}") from None
    f_rows = ev.jacobian(traced.next_nodes)
    y_rows = ev.jacobian(traced.output_nodes)
    return Evaluation(
        f=np.array([ev.value(i) for i in traced.next_nodes]),
        y=np.array([ev.value(i) for i in traced.output_nodes]),
        A=f_rows[:, :n],
        B=f_rows[:, n:],
        C=y_rows[:, :n],
        D=y_rows[:, n:],
        extra=np.array([ev.value(i) for i in extra]),
        extra_rows=ev.jacobian(list(extra)),
    )


def evaluate_at(
    traced: SelectionProgram,
    point: OperatingPoint,
    x: Sequence[float] | None = None,
    u: Sequence[float] | None = None,
    extra: Sequence[int] = (),
) -> Evaluation:
    """:func:`evaluate` at ``point``, with its kept states replaced by ``x`` and its inputs by
    ``u`` where they are given."""
    flat = point.flat_states()
    if x is not None:
        for i, value in zip(traced.selection.states, x, strict=True):
            flat[i] = float(value)
    inputs = point.inputs if u is None else u
    return evaluate(traced, point.time, flat, point.held(), inputs, extra)


def _call(block: Any, name: str, stage: str, *args: Any) -> Any:
    try:
        return getattr(block, stage)(*args)
    except Exception as exc:  # any failure on traced values: the block cannot be traced
        kind = block.type_name or type(block).__name__
        detail = f"{type(exc).__name__}: {exc}" if not isinstance(exc, TracingError) else str(exc)
        raise LinearizationError(
            f"block {name!r} ({kind}) cannot be linearized: its {stage}() does not trace "
            f"({detail})",
            block=name,
        ) from exc
