"""Linearization of a continuous loop: A = ∂f/∂y of the right-hand side the solver integrates.

A diagram whose states are all continuous (:func:`~blocks.analysis.loop_kind.loop_kind`
says ``continuous``) is the ODE dy/dt = f(t, y) between events: y is every
continuous state component (the solver's vector), f the blocks evaluated at
minor steps followed by the continuous blocks' ``derivatives``. Around a point
of a run, at time t0 with state y0 (the run state there), the loop is
dy/dt ≈ f(t0, y0) + A (y − y0) with A = ∂f/∂y (1/s), whose eigenvalues are the
closed-loop poles s.

* **Exact.** The right-hand side is the traced program the solver itself runs
  (:func:`~blocks.engine.trace.continuous_trace.trace_continuous`), and A is its
  forward-mode derivative (:mod:`blocks.engine.trace.jacobian`): exact to
  round-off, no step to choose.
* **Finite differences** where the trace does not allow it (a block that does
  not trace, an op without a derivative rule, a point where a rule is
  undefined): central differences of the blocks' own right-hand side, with the
  step of the sampled loop (eps^(1/3)·max(1, |y_i|)); the result says why.
* Sources that are functions of time are held at t0 (their values there); the
  discrete components of continuous blocks (modes such as a contact flag) are
  held too: they change only at events, so between events they are parameters
  of f, not states.
"""

from __future__ import annotations

import control
import numpy as np

from blocks.analysis.continuous_loop import ContinuousLinearization
from blocks.analysis.linearize import KINK_TOLERANCE, RELATIVE_STEP, run_state_at
from blocks.analysis.loop_kind import loop_kind
from blocks.analysis.state_vector import layout_for
from blocks.engine.continuous.interpreted import InterpretedFunctions
from blocks.engine.diagram import Diagram
from blocks.engine.simulator import RunState, Simulator
from blocks.engine.trace.continuous_trace import trace_continuous
from blocks.engine.trace.jacobian import JacobianError, Seeds, differentiate
from blocks.engine.trace.tracer import TracingError
from blocks.errors import DiagramError


def linearize_continuous(
    diagram: Diagram | Simulator,
    *,
    at: float | None = None,
    state: RunState | None = None,
    base_step: float | None = None,
    exact: bool = True,
) -> ContinuousLinearization:
    """Linearize the continuous loop of ``diagram`` at time ``at`` of its run (s), or at ``state``.

    ``exact=False`` takes finite differences even where the exact Jacobian is
    available (to compare them). A hybrid or discrete diagram is refused:
    :func:`~blocks.analysis.linearize.linearize_loop` linearizes its sampled loop.
    """
    sim, start = run_state_at(diagram, at=at, state=state, base_step=base_step)
    kind = loop_kind(sim)
    if kind.kind != "continuous":
        raise DiagramError(
            f"diagram {sim.diagram.name!r} is not continuous ({kind.why}); "
            "linearize_loop linearizes its sampled loop"
        )
    part = sim.continuous
    assert part is not None
    t0 = start.k * sim.base_step
    names = layout_for(sim, start.k).names
    y_names = [names[i] for i in part.y_index]
    y0 = np.array([float(c) for s in start.states for c in s])[list(part.y_index)]
    note, nonsmooth = None, []
    try:
        if not exact:
            raise JacobianError("finite differences were asked for")
        A = exact_jacobian(sim, start)
        method = "exact"
    except (TracingError, JacobianError) as exc:
        A, nonsmooth = rhs_differences(sim, start)
        method, note = "finite differences", str(exc)
        nonsmooth = [y_names[i] for i in nonsmooth]
    n = len(y_names)
    system = control.ss(
        A,
        np.zeros((n, 0)),
        np.zeros((0, n)),
        np.zeros((0, 0)),
        0,
        states=y_names,
        name=f"{sim.diagram.name}_loop",
    )
    return ContinuousLinearization(
        system=system,
        tick=start.k,
        time=t0,
        base_step=sim.base_step,
        operating_point=y0,
        method=method,
        note=note,
        held_modes=_held_modes(sim, start, names),
        nonsmooth=nonsmooth,
    )


def exact_jacobian(sim: Simulator, start: RunState) -> np.ndarray:
    """∂f/∂y of the traced right-hand side at ``start`` (TracingError, JacobianError if not)."""
    part = sim.continuous
    assert part is not None
    rhs = trace_continuous(sim.plan, part).rhs
    outputs = [node for _, node in sorted(rhs.state_writes)]
    evaluation = differentiate(
        rhs.program,
        outputs,
        Seeds(states=tuple(part.y_index)),
        t=start.k * sim.base_step,
        states=[float(c) for s in start.states for c in s],
        held=[float(c) for v in start.values for c in v],
        block_names=list(sim.diagram.blocks),
    )
    return evaluation.jacobian(outputs)


def rhs_differences(sim: Simulator, start: RunState) -> tuple[np.ndarray, list[int]]:
    """∂f/∂y by central differences of the blocks' right-hand side, and where it has a kink."""
    part = sim.continuous
    assert part is not None
    functions = InterpretedFunctions(sim.plan, part, None)
    t0 = start.k * sim.base_step
    args = (list(start.states), list(start.values))
    y0 = functions.gather(start.states)

    def f(y: np.ndarray) -> np.ndarray:
        out = np.empty(part.size)
        functions.rhs(t0, y, args, out)
        return out

    f0 = f(y0)
    A = np.zeros((part.size, part.size))
    kinks = []
    for i in range(part.size):
        h = RELATIVE_STEP * max(1.0, abs(y0[i]))
        plus, minus = y0.copy(), y0.copy()
        plus[i] += h
        minus[i] -= h
        f_plus, f_minus = f(plus), f(minus)
        A[:, i] = (f_plus - f_minus) / (plus[i] - minus[i])
        forward = (f_plus - f0) / (plus[i] - y0[i])
        backward = (f0 - f_minus) / (y0[i] - minus[i])
        scale = np.max(np.abs(A[:, i]), initial=0.0) + 1e-8
        if np.max(np.abs(forward - backward), initial=0.0) > KINK_TOLERANCE * scale:
            kinks.append(i)
    return A, kinks


def _held_modes(sim: Simulator, start: RunState, names: list[str]) -> dict[str, float]:
    """The discrete components of the continuous blocks and their values at ``start``."""
    part = sim.continuous
    assert part is not None
    held = {}
    for b in part.blocks:
        block = sim.diagram.blocks[b.name]
        state = start.states[b.index]
        for i in range(block.continuous_states, len(state)):
            held[names[b.state_offset + i]] = float(state[i])
    return held
