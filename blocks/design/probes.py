"""Where a parameter enters a run's traced program, and the derivatives of what it moves.

A block folds what it computes from its parameters before the tick is traced (a
filter's discretized matrices, ``Kp·dt``), so a parameter reaches the traced
program as constants that are functions of it, and the run's initial states and
outputs may be too. Which ones, and their derivatives, are found by experiment,
as the FMU export finds its parameters (:mod:`fmu.export.parameters`): the diagram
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
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.design.errors import DesignError
from blocks.design.parameters import Parameter, with_values
from blocks.engine.backend import SCALAR
from blocks.engine.diagram import Diagram
from blocks.engine.schedule import compile_plan
from blocks.engine.trace.diagram_trace import DiagramTrace, trace_plan
from blocks.engine.trace.structure import same_structure

#: The probe step, relative to the parameter's value (absolute for a parameter at 0).
RELATIVE_STEP = 1e-4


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


def trace_of(diagram: Diagram, base_step: float | None) -> DiagramTrace:
    """The traced programs of a single run, equal constants kept apart (a parameter's
    constant must not be one node with another constant of the same value)."""
    return trace_plan(compile_plan(diagram, SCALAR, base_step), merge_constants=False)


def initial_vectors(diagram: Diagram) -> tuple[np.ndarray, np.ndarray]:
    """The flat initial states and initial outputs of the diagram's blocks, in diagram order."""
    blocks = list(diagram.blocks.values())
    states = [float(c) for b in blocks for c in b.initial_state()]
    values = [float(c) for b in blocks for port in b.initial_output() for c in port]
    return np.array(states), np.array(values)


def probe(
    diagram: Diagram,
    parameters: Sequence[Parameter],
    values: Sequence[float],
    base_step: float | None,
) -> Probed:
    """Trace the run at ``values`` and find the derivatives of its constants and initial
    vectors with respect to each parameter (see the module doc)."""
    nominal = with_values(diagram, parameters, values)
    trace = trace_of(nominal, base_step)
    states, held = initial_vectors(nominal)
    constants: dict[tuple[int, int], list[Any]] = {}
    d_states = np.zeros((len(parameters), states.size))
    d_values = np.zeros((len(parameters), held.size))
    for j, parameter in enumerate(parameters):
        p = float(values[j])
        h = RELATIVE_STEP * abs(p) if p != 0.0 else RELATIVE_STEP
        sides = []
        for value in (p - h, p + h):
            shifted = list(values)
            shifted[j] = value
            built = with_values(diagram, parameters, shifted)
            probed = trace_of(built, base_step)
            if not same_structure(trace, probed):
                raise DesignError(
                    f"parameter {parameter.name!r} shapes the program (a branch, a size or a "
                    f"sample time depends on its value, between {p - h:.6g} and {p + h:.6g}): "
                    "it has no derivative to follow",
                    block=parameter.targets[0].block,
                )
            sides.append((value, probed, *initial_vectors(built)))
        (lo, below, s_lo, v_lo), (hi, above, s_hi, v_hi) = sides
        width = hi - lo
        for key, d in _constant_slopes(trace, below, above, p, lo, hi, width).items():
            constants.setdefault(key, [None] * len(parameters))[j] = d
        d_states[j] = _slopes(states, s_lo, s_hi, p, lo, hi, width)
        d_values[j] = _slopes(held, v_lo, v_hi, p, lo, hi, width)
    return Probed(trace, constants, states, held, d_states, d_values)


def _constant_slopes(
    trace: DiagramTrace,
    below: DiagramTrace,
    above: DiagramTrace,
    p: float,
    lo: float,
    hi: float,
    width: float,
) -> dict[tuple[int, int], Any]:
    """∂c/∂p of every constant of ``trace`` that the probes moved."""
    found: dict[tuple[int, int], Any] = {}
    for k, tick in enumerate(trace.programs):
        low, high = below.programs[k].program.nodes, above.programs[k].program.nodes
        for i, node in enumerate(tick.program.nodes):
            if node.op != "const":
                continue
            if not node.shape:
                c, a, b = float(node.attr), float(low[i].attr), float(high[i].attr)
                if _same(a, c) and _same(b, c):
                    continue
                found[(k, i)] = float(_slopes(*map(np.atleast_1d, (c, a, b)), p, lo, hi, width)[0])
                continue
            c, a, b = (np.asarray(n.attr, dtype=float) for n in (node, low[i], high[i]))
            if np.array_equal(a, c, equal_nan=True) and np.array_equal(b, c, equal_nan=True):
                continue
            slope = _slopes(c.reshape(-1), a.reshape(-1), b.reshape(-1), p, lo, hi, width)
            found[(k, i)] = slope.reshape(c.shape)
    return found


def _same(a: float, b: float) -> bool:
    return a == b or (a != a and b != b)


def _slopes(
    mid: np.ndarray, low: np.ndarray, high: np.ndarray, p: float, lo: float, hi: float, width: float
) -> np.ndarray:
    """Central differences of the components, ±1 exactly where a component is ±p itself."""
    with np.errstate(invalid="ignore", over="ignore"):
        slope = (high - low) / width
    itself = (mid == p) & (low == lo) & (high == hi)
    opposite = (mid == -p) & (low == -lo) & (high == -hi)
    slope = np.where(itself, 1.0, np.where(opposite, -1.0, slope))
    return np.where(np.isnan(slope) & (low == high), 0.0, slope)
