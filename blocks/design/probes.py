"""Where a parameter enters a run's traced program, and the derivatives of what it moves.

A block folds what it computes from its parameters before the tick is traced (a
filter's discretized matrices, ``Kp·dt``), so a parameter reaches the traced
program as constants that are functions of it, and the run's initial states and
outputs may be too. Which ones, and their derivatives, are found by experiment,
as the FMU export finds its parameters (:mod:`blocks.codegen.parameters`): the diagram
is built again with the parameter at p − h and p + h, traced again, and the two
traces compared with the nominal one. The structure must not change (a parameter
that shapes the program, a branch, a size or a sample time, has no derivative); a
constant c that changed has

    ∂c/∂p = (c(p + h) − c(p − h)) / 2h,

a central difference of the blocks' own construction: exact, to the rounding of
the constant, for a constant that is the parameter itself or affine in it (the
gains, the wall's stiffness, the numerators of a filter), and accurate to about
(h/p)² ≈ 1e-8 relative for one derived through a nonlinear function (a pole of a
discretized filter). A constant equal to ±p at all three points has derivative ±1
exactly. Everything downstream of the constants, through every tick of the run,
is differentiated exactly (:mod:`blocks.engine.trace.tangent`).

The parameters whose blocks take ``Members`` are probed in one members trace, the
others one by one. When every constant and initial value the probes moved is affine
in the parameters (the gains, the wall's stiffness and damping of Figure 1), a study
at other points does not probe again: the trace at the new point is made, each of
its constants checked to be the old one carried along its slope, and the slopes
kept (:func:`follow`); one that is not (a constant that was affine only near the old
point) makes the point probed afresh.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.design.errors import DesignError
from blocks.design.parameters import Parameter, with_values
from blocks.engine.backend import SCALAR, member_backend
from blocks.engine.diagram import Diagram
from blocks.engine.members import Members
from blocks.engine.schedule import compile_plan
from blocks.engine.trace.diagram_trace import DiagramTrace, trace_plan
from blocks.engine.trace.ir import is_member_constant
from blocks.engine.trace.structure import same_structure

#: The probe step, relative to the parameter's value (absolute for a parameter at 0).
RELATIVE_STEP = 1e-4
#: A second difference over the probes at most this (relative) is rounding: the constant is
#: affine in the parameter (a nonlinear one shows (h/p)² ≈ 1e-8 of its curvature).
AFFINE = 1e-12
#: How close (relative) a constant must be to its value carried along the slopes for
#: :func:`follow` to take the slopes as they are.
FOLLOWED = 1e-9


@dataclass
class Probed:
    """The nominal trace of a run and the derivatives of what its parameters move.

    ``constants[(program, node)]`` gives, per parameter, ∂c/∂p_j of a constant
    node (a float, or an array for a constant array; None where p_j does not move
    it); ``states`` and ``values`` are the initial flat states and held values,
    ``d_states`` and ``d_values`` their derivatives (parameters × components).
    """

    trace: DiagramTrace
    constants: dict[tuple[int, int], list[Any]]
    states: np.ndarray
    values: np.ndarray
    d_states: np.ndarray
    d_values: np.ndarray
    #: Whether every constant and initial value the probes moved is affine in the parameters
    #: (its second difference over the probes is rounding): then :func:`follow` may carry the
    #: derivatives to other points without probing.
    affine: bool = True
    #: The parameters' values it was probed at.
    at: np.ndarray | None = None


def trace_of(diagram: Diagram, base_step: float | None) -> DiagramTrace:
    """The traced programs of a single run, equal constants kept apart (a parameter's
    constant must not be one node with another constant of the same value)."""
    return trace_plan(compile_plan(diagram, SCALAR, base_step), merge_constants=False)


def initial_vectors(diagram: Diagram, members: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The flat initial states and initial outputs of the diagram's blocks, in diagram order
    (with ``members``, one row per member)."""
    blocks = list(diagram.blocks.values())
    states = [c for b in blocks for c in b.initial_state()]
    values = [c for b in blocks for port in b.initial_output() for c in port]
    if members is None:
        return np.array(states, dtype=float), np.array(values, dtype=float)
    return tuple(  # type: ignore[return-value]
        np.stack([np.broadcast_to(np.asarray(c, dtype=float), (members,)) for c in part], 1)
        if part
        else np.zeros((members, 0))
        for part in (states, values)
    )


def probe(
    diagram: Diagram,
    parameters: Sequence[Parameter],
    values: Sequence[float],
    base_step: float | None,
) -> Probed:
    """Trace the run at ``values`` and find the derivatives of its constants and initial
    vectors with respect to each parameter (see the module doc).

    The parameters whose blocks take ``Members`` are probed together, in one members
    trace (member 2j at p_j − h, 2j + 1 at p_j + h, the others at their values); the
    others one by one, each side a trace of its own.
    """
    nominal = with_values(diagram, parameters, values)
    trace = trace_of(nominal, base_step)
    if trace.opaque:
        name, why = next(iter(trace.opaque.items()))
        raise DesignError(
            f"block {name!r} cannot be differentiated: it is not traced ({why})", block=name
        )
    states, held = initial_vectors(nominal)
    found = Probed(
        trace,
        {},
        states,
        held,
        np.zeros((len(parameters), states.size)),
        np.zeros((len(parameters), held.size)),
    )
    found.at = np.asarray(values, dtype=float).copy()
    steps = [_step(float(v)) for v in values]
    together = [j for j, p in enumerate(parameters) if _takes_members(diagram, p)]
    if together and not _probe_together(
        found, diagram, parameters, values, steps, together, base_step
    ):
        together = []
    for j in range(len(parameters)):
        if j not in together:
            _probe_alone(found, diagram, parameters, values, steps, j, base_step)
    return found


def _step(p: float) -> float:
    return RELATIVE_STEP * abs(p) if p != 0.0 else RELATIVE_STEP


def _shapes_program(parameter: Parameter, p: float, h: float) -> DesignError:
    return DesignError(
        f"parameter {parameter.name!r} shapes the program (a branch, a size or a sample time "
        f"depends on its value, between {p - h:.6g} and {p + h:.6g}): it has no derivative to "
        "follow",
        block=parameter.targets[0].block,
    )


def _probe_alone(
    found: Probed,
    diagram: Diagram,
    parameters: Sequence[Parameter],
    values: Sequence[float],
    steps: Sequence[float],
    j: int,
    base_step: float | None,
) -> None:
    """Parameter j probed on its own: the diagram built and traced at p − h and at p + h."""
    p, h = float(values[j]), steps[j]
    sides = []
    for value in (p - h, p + h):
        shifted = list(values)
        shifted[j] = value
        built = with_values(diagram, parameters, shifted)
        probed = trace_of(built, base_step)
        if not same_structure(found.trace, probed):
            raise _shapes_program(parameters[j], p, h)
        sides.append((value, probed, *initial_vectors(built)))
    (lo, below, s_lo, v_lo), (hi, above, s_hi, v_hi) = sides
    for key, d in _constant_slopes(found, below, above, p, lo, hi, hi - lo).items():
        found.constants.setdefault(key, [None] * len(parameters))[j] = d
    found.d_states[j] = _slopes(found.states, s_lo, s_hi, p, lo, hi, hi - lo, found)
    found.d_values[j] = _slopes(found.values, v_lo, v_hi, p, lo, hi, hi - lo, found)


def _takes_members(diagram: Diagram, parameter: Parameter) -> bool:
    """Whether every block the parameter goes to can be built with ``Members`` of it."""
    for target in parameter.targets:
        block = diagram.blocks[target.block]
        if target.component is not None or block.members is not None:
            return False
        value = block.parameters()[target.key]
        try:
            type(block)(**{**block.parameters(), target.key: Members([value, value])})
        except Exception:  # the block refuses one value per member: probed alone
            return False
    return True


def _probe_together(
    found: Probed,
    diagram: Diagram,
    parameters: Sequence[Parameter],
    values: Sequence[float],
    steps: Sequence[float],
    together: Sequence[int],
    base_step: float | None,
) -> bool:
    """The parameters ``together`` probed in one members trace; False when that trace is not
    the single one's with other constants (then each is probed alone)."""
    n = 2 * len(together)
    columns = np.tile(np.asarray(values, dtype=float)[:, None], (1, n))
    for k, j in enumerate(together):
        columns[j, 2 * k] -= steps[j]
        columns[j, 2 * k + 1] += steps[j]
    per_member = [
        Members(list(row)) if j in together else float(values[j]) for j, row in enumerate(columns)
    ]
    try:
        built = with_values(diagram, parameters, per_member)
        members = trace_plan(
            compile_plan(built, member_backend(n), base_step), merge_constants=False
        )
        states, held = initial_vectors(built, n)
    except Exception:  # a block takes Members alone but not together: probe one by one
        return False
    if not same_structure(found.trace, members):
        return False
    for k, tick in enumerate(found.trace.programs):
        nodes = members.programs[k].program.nodes
        for i, node in enumerate(tick.program.nodes):
            attr = nodes[i].attr
            if node.op != "const" or not is_member_constant(attr, node.shape):
                continue
            c = np.asarray(node.attr, dtype=float).reshape(-1)
            for m, j in enumerate(together):
                low, high = (np.asarray(attr[2 * m + e], dtype=float).reshape(-1) for e in (0, 1))
                if np.array_equal(low, c, equal_nan=True) and np.array_equal(
                    high, c, equal_nan=True
                ):
                    continue
                p, h = float(values[j]), steps[j]
                slope = _slopes(c, low, high, p, p - h, p + h, 2 * h, found)
                d = slope.reshape(node.shape) if node.shape else float(slope[0])
                found.constants.setdefault((k, i), [None] * len(parameters))[j] = d
    for m, j in enumerate(together):
        p, h = float(values[j]), steps[j]
        sides = (p, p - h, p + h, 2 * h, found)
        found.d_states[j] = _slopes(found.states, states[2 * m], states[2 * m + 1], *sides)
        found.d_values[j] = _slopes(found.values, held[2 * m], held[2 * m + 1], *sides)
    return True


def _constant_slopes(
    found: Probed,
    below: DiagramTrace,
    above: DiagramTrace,
    p: float,
    lo: float,
    hi: float,
    width: float,
) -> dict[tuple[int, int], Any]:
    """∂c/∂p of every constant of ``found.trace`` that the probes moved."""
    slopes: dict[tuple[int, int], Any] = {}
    for k, tick in enumerate(found.trace.programs):
        low, high = below.programs[k].program.nodes, above.programs[k].program.nodes
        for i, node in enumerate(tick.program.nodes):
            if node.op != "const":
                continue
            if not node.shape:
                c, a, b = float(node.attr), float(low[i].attr), float(high[i].attr)
                if _same(a, c) and _same(b, c):
                    continue
                three = map(np.atleast_1d, (c, a, b))
                slopes[(k, i)] = float(_slopes(*three, p, lo, hi, width, found)[0])
                continue
            c, a, b = (np.asarray(n.attr, dtype=float) for n in (node, low[i], high[i]))
            if np.array_equal(a, c, equal_nan=True) and np.array_equal(b, c, equal_nan=True):
                continue
            slope = _slopes(c.reshape(-1), a.reshape(-1), b.reshape(-1), p, lo, hi, width, found)
            slopes[(k, i)] = slope.reshape(c.shape)
    return slopes


def _same(a: float, b: float) -> bool:
    return a == b or (a != a and b != b)


def _slopes(
    mid: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    p: float,
    lo: float,
    hi: float,
    width: float,
    found: Probed,
) -> np.ndarray:
    """Central differences of the components, ±1 exactly where a component is ±p itself;
    ``found.affine`` turns False where a component's second difference is not rounding."""
    with np.errstate(invalid="ignore", over="ignore"):
        slope = (high - low) / width
        curvature = np.abs(high - 2.0 * mid + low)
    scale = np.maximum(np.abs(mid), np.maximum(np.abs(low), np.abs(high)))
    if found.affine and not np.all(curvature <= AFFINE * scale):
        found.affine = False
    itself = (mid == p) & (low == lo) & (high == hi)
    opposite = (mid == -p) & (low == -lo) & (high == -hi)
    slope = np.where(itself, 1.0, np.where(opposite, -1.0, slope))
    return np.where(np.isnan(slope) & (low == high), 0.0, slope)


def follow(
    model: Probed,
    diagram: Diagram,
    parameters: Sequence[Parameter],
    values: Sequence[float],
    base_step: float | None,
) -> Probed | None:
    """The probes of ``values`` without probing, from those of an affine ``model``: the
    trace at ``values`` is made, and every one of its constants and initial values must be
    the model's carried along its slopes, c + Σ ∂c/∂p_j (p_j − p_j⁰) (to :data:`FOLLOWED`,
    relative); then the slopes are the model's. None when the structure or a value differs
    (a constant not affine after all): probe again."""
    if not model.affine or model.at is None:
        return None
    step = np.asarray(values, dtype=float) - model.at
    nominal = with_values(diagram, parameters, values)
    trace = trace_of(nominal, base_step)
    if not same_structure(model.trace, trace):
        return None
    for k, tick in enumerate(model.trace.programs):
        nodes = trace.programs[k].program.nodes
        for i, node in enumerate(tick.program.nodes):
            if node.op != "const":
                continue
            slopes = model.constants.get((k, i))
            if slopes is None:  # it must not have moved
                if node.shape:
                    if not np.array_equal(node.attr, nodes[i].attr, equal_nan=True):
                        return None
                elif not _same(float(node.attr), float(nodes[i].attr)):
                    return None
                continue
            predicted = np.asarray(node.attr, dtype=float)
            for d, dp in zip(slopes, step, strict=True):
                if d is not None:
                    predicted = predicted + np.asarray(d) * dp
            if not _close(np.asarray(nodes[i].attr, dtype=float), predicted):
                return None
    states, held = initial_vectors(nominal)
    if not _close(states, model.states + step @ model.d_states):
        return None
    if not _close(held, model.values + step @ model.d_values):
        return None
    return Probed(
        trace,
        model.constants,
        states,
        held,
        model.d_states,
        model.d_values,
        True,
        np.asarray(values, dtype=float).copy(),
    )


def _close(actual: np.ndarray, predicted: np.ndarray) -> bool:
    scale = np.maximum(np.abs(actual), np.abs(predicted))
    with np.errstate(invalid="ignore"):
        near = np.abs(actual - predicted) <= FOLLOWED * scale
    return bool(np.all(near | (actual == predicted)))
