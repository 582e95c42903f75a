"""Transfers of a continuous loop between named signals, and the loop broken at one.

The continuous counterparts of :func:`~blocks.analysis.analysis_point.signal_transfer`
and :func:`~blocks.analysis.analysis_point.loop_transfer`, for a diagram whose
states are all continuous: a continuous python-control StateSpace (dt = 0)
from an input u at a signal to an output signal, around a point (t0, y0) of a run.

The diagram is evaluated as the solver evaluates it at a minor step — every
block's outputs in schedule order, then the continuous blocks' derivatives —
with one change at the analysis point: right after its block computes the
signal, what the rest of the diagram reads is u (the loop broken: ``replace``)
or the signal plus u (an additive disturbance). The outputs are the signal as
computed (a broken loop) or the target signal as the diagram sees it. The one
evaluation runs on traced values, whose program is differentiated exactly
(:mod:`blocks.engine.trace.jacobian`) into A, B, C, D; where the diagram does not
trace (or an op has no derivative rule) it runs on floats and is differentiated
by central differences, and the result says why.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from blocks.analysis.analysis_point import Signal, resolve_signal
from blocks.analysis.linearize import RELATIVE_STEP
from blocks.analysis.state_vector import layout_for
from blocks.engine.recorder import Recorder
from blocks.engine.simulator import RunState, Simulator
from blocks.engine.trace.diagram_trace import node_of, offsets
from blocks.engine.trace.jacobian import JacobianError, Seeds, differentiate
from blocks.engine.trace.tracer import Recording, TracingError


@dataclass
class IOSystem:
    """A linearized continuous transfer and how it was found (``exact`` or finite differences)."""

    system: control.StateSpace
    method: str
    note: str | None = None


def continuous_loop_transfer(sim: Simulator, start: RunState, signal: str) -> IOSystem:
    """The loop transfer L = −G of the continuous loop broken at ``signal``."""
    point = resolve_signal(sim, signal)
    found = io_system(sim, start, point, point, replace=True)
    g = found.system
    loop = control.ss(
        g.A,
        g.B,
        -np.asarray(g.C),
        -np.asarray(g.D),
        0,
        states=g.state_labels,
        inputs=g.input_labels,
        outputs=[f"{n}_return" for n in point.names],
        name=f"L_{point.label}",
    )
    return IOSystem(loop, found.method, found.note)


def continuous_component_loops(sim: Simulator, start: RunState, signal: str) -> dict[str, IOSystem]:
    """The SISO loop transfer of each component of ``signal`` (the others closed)."""
    point = resolve_signal(sim, signal)
    return {
        name: continuous_loop_transfer(sim, start, name)
        for name in (f"{point.block}.{point.port}[{i}]" for i in point.components)
    }


def continuous_signal_transfer(
    sim: Simulator, start: RunState, from_signal: str, to_signal: str
) -> IOSystem:
    """The transfer from an additive disturbance on ``from_signal`` to ``to_signal``."""
    source, target = resolve_signal(sim, from_signal), resolve_signal(sim, to_signal)
    return io_system(sim, start, source, target, replace=False)


def io_system(
    sim: Simulator, start: RunState, source: Signal, target: Signal, *, replace: bool
) -> IOSystem:
    """The continuous StateSpace from u at ``source`` to ``target`` (see the module docstring)."""
    part = sim.continuous
    assert part is not None
    names = layout_for(sim, start.k).names
    y_names = [names[i] for i in part.y_index]
    try:
        (A, B, C, D), method, note = _exact(sim, start, source, target, replace), "exact", None
    except (TracingError, JacobianError) as exc:
        A, B, C, D = _differences(sim, start, source, target, replace)
        method, note = "finite differences", str(exc)
    same = replace and target == source
    return IOSystem(
        control.ss(
            A,
            B,
            C,
            D,
            0,
            states=y_names,
            inputs=[f"{name}_in" for name in source.names],
            outputs=source.names if same else target.names,
            name=f"{source.label}_to_{target.label}",
        ),
        method,
        note,
    )


def evaluate(
    sim: Simulator,
    t: Any,
    state_of: Callable[[int], tuple],
    held: Callable[[int], Any],
    u: Sequence[Any],
    source: Signal,
    target: Signal,
    replace: bool,
    recording: Recording | None = None,
) -> tuple[list, list]:
    """dy/dt and the output signal at one point, u acting at ``source``: floats or traced.

    ``state_of(b)`` gives block b's state, ``held(j)`` flat value j where nothing
    computed it (an output read before its block ran); ``recording``, when
    tracing, is told which block and stage records.
    """
    plan = sim.plan
    diagram = plan.diagram
    part = sim.continuous
    assert part is not None
    value_offset = offsets([p.width for b in diagram.blocks.values() for p in b.output_ports])
    current: dict[int, Any] = {}

    def inputs_of(name: str) -> tuple:
        slot = plan.slots[name]
        ports = diagram.blocks[name].input_ports
        return tuple(
            tuple(_read(current, held, value_offset[s] + i) for i in range(p.width))
            for s, p in zip(slot.inputs, ports, strict=True)
        )

    computed: list = []
    for name in plan.order:
        block, slot = diagram.blocks[name], plan.slots[name]
        if isinstance(block, Recorder) or not block.output_ports:
            continue
        _stage(recording, slot.index, "output", block, name)
        out = _call(recording, name, block.output, t, state_of(slot.index), inputs_of(name))
        for s, comps in zip(slot.outputs, out, strict=True):
            for i, v in enumerate(comps):
                current[value_offset[s] + i] = v
        if name == source.flat.block:
            base = value_offset[source.slot]
            for k, i in enumerate(source.components):
                computed.append(current[base + i])
                current[base + i] = u[k] if replace else current[base + i] + u[k]
    dy: list = []
    for b in part.blocks:
        if not b.y:
            continue
        block = diagram.blocks[b.name]
        _stage(recording, b.index, "derivatives", block, b.name)
        dy += list(
            _call(recording, b.name, block.derivatives, t, state_of(b.index), inputs_of(b.name))
        )
    if replace and target == source:
        return dy, computed
    base = value_offset[target.slot]
    return dy, [_read(current, held, base + i) for i in target.components]


def _read(current: dict[int, Any], held: Callable[[int], Any], j: int) -> Any:
    if j not in current:
        current[j] = held(j)
    return current[j]


def _stage(recording: Recording | None, index: int, stage: str, block: Any, name: str) -> None:
    if recording is None:
        return
    if not block.traceable or not block.rewindable:
        raise TracingError(f"block {name!r} runs code that is not traced")
    recording.block, recording.stage = index, stage


def _call(recording: Recording | None, name: str, fn: Callable, *args: Any) -> Any:
    if recording is None:
        return fn(*args)
    try:
        return fn(*args)
    except TracingError as exc:
        raise TracingError(f"block {name!r}: {exc}") from exc
    except Exception as exc:  # any failure on traced values: not traceable
        raise TracingError(f"block {name!r} failed on traced values: {exc}") from exc


def _exact(
    sim: Simulator, start: RunState, source: Signal, target: Signal, replace: bool
) -> tuple[np.ndarray, ...]:
    part = sim.continuous
    assert part is not None
    offset = offsets([len(s) for s in start.states])
    rec = Recording()
    t = rec.leaf("time", None)
    m = len(source.components)
    u = [rec.leaf("arg", k) for k in range(m)]

    def state_of(b: int) -> tuple:
        return tuple(rec.leaf("state", offset[b] + i) for i in range(len(start.states[b])))

    dy, out = evaluate(
        sim, t, state_of, lambda j: rec.leaf("held", j), u, source, target, replace, rec
    )
    dy_nodes = [node_of(rec, v) for v in dy]
    out_nodes = [node_of(rec, v) for v in out]
    leaves = {
        "t": start.k * sim.base_step,
        "states": [float(c) for s in start.states for c in s],
        "held": [float(c) for v in start.values for c in v],
        "block_names": list(sim.diagram.blocks),
    }
    if replace:  # u at the operating point is the signal as computed (it does not depend on u)
        first = differentiate(rec.program, out_nodes, Seeds(), args=[0.0] * m, **leaves)
        u0 = [first.value(n) for n in out_nodes]
    else:
        u0 = [0.0] * m
    seeds = Seeds(states=tuple(part.y_index), args=tuple(range(m)))
    ev = differentiate(rec.program, dy_nodes + out_nodes, seeds, args=u0, **leaves)
    f_rows, y_rows = ev.jacobian(dy_nodes), ev.jacobian(out_nodes)
    n = part.size
    return f_rows[:, :n], f_rows[:, n:], y_rows[:, :n], y_rows[:, n:]


def _differences(
    sim: Simulator, start: RunState, source: Signal, target: Signal, replace: bool
) -> tuple[np.ndarray, ...]:
    part = sim.continuous
    assert part is not None
    t0 = start.k * sim.base_step
    flat_values = [c for v in start.values for c in v]
    y0 = np.array([float(c) for s in start.states for c in s])[list(part.y_index)]
    m = len(source.components)

    def f(y: np.ndarray, u: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        states = _with_y(sim, start.states, y)
        dy, out = evaluate(
            sim, t0, states.__getitem__, flat_values.__getitem__, u, source, target, replace
        )
        return np.asarray(dy, dtype=float), np.asarray(out, dtype=float)

    if replace:
        _, u_first = f(y0, [0.0] * m)
        u0 = u_first
    else:
        u0 = np.zeros(m)
    n = part.size
    _, out0 = f(y0, u0)
    J_f, J_y = np.zeros((n, n + m)), np.zeros((out0.size, n + m))
    for i in range(n + m):
        y_plus, y_minus, u_plus, u_minus = y0.copy(), y0.copy(), u0.copy(), u0.copy()
        point = y_plus if i < n else u_plus
        other = y_minus if i < n else u_minus
        j = i if i < n else i - n
        h = RELATIVE_STEP * max(1.0, abs(point[j]))
        point[j] += h
        other[j] -= h
        width = point[j] - other[j]
        f_plus, out_plus = f(y_plus, u_plus)
        f_minus, out_minus = f(y_minus, u_minus)
        J_f[:, i] = (f_plus - f_minus) / width
        J_y[:, i] = (out_plus - out_minus) / width
    return J_f[:, :n], J_f[:, n:], J_y[:, :n], J_y[:, n:]


def _with_y(sim: Simulator, states: Sequence[tuple], y: np.ndarray) -> list[tuple]:
    """The run's block states with their continuous components from ``y``."""
    part = sim.continuous
    assert part is not None
    out = list(states)
    for b in part.blocks:
        block = sim.diagram.blocks[b.name]
        old = out[b.index]
        out[b.index] = (
            *(float(v) for v in y[b.y.start : b.y.stop]),
            *old[block.continuous_states :],
        )
    return out
