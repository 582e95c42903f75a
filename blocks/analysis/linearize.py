"""Closed-loop linearization of the sampled loop: the Jacobian of the diagram's tick map.

A diagram run by the simulator is a discrete-time system on the flat vector x
of all block states: x[k+1] = f_k(x[k]). A plant that integrates its dynamics
over the tick inside its block is part of f_k; so are the continuous states of
a hybrid diagram (continuous blocks and discrete ones), which the engine's
solver integrates from tick to tick: the map over the window then includes the
solver between ticks, and its Jacobian is the exact sampled (zero-order-hold)
loop of the continuous plant, to the solver's tolerance. Every evaluation of
the map starts the solver afresh (no step size carried over from the previous
one), so that F depends on x alone. (A diagram whose states are all continuous
has an exact continuous linearization instead:
:mod:`blocks.analysis.continuous_linearization`.)

Around a point of a run, at tick k, the map over one window of N ticks,
x[k+N] = F(x[k]), has the Jacobian A = dF/dx; its eigenvalues are the
closed-loop poles of the digital loop, and ``control.ss(A, ...)`` with
dt = N·base_step is the linearized loop.

* The window N is the plan's hyperperiod: with blocks slower than the base
  step, the one-tick map changes from tick to tick (periodic), and only the
  map over a whole hyperperiod (the monodromy map) has eigenvalues that mean
  something. For a single-rate diagram N = 1 and dt is the base step.
* The exogenous inputs (sources that are functions of time, the desired
  trajectory) are held at their values along the nominal trajectory: the
  perturbed states are replayed over the same ticks, so every time-varying
  source produces exactly the value it produced in the nominal run. This is
  what a linearization around a trajectory point is.
* Outputs that blocks hold between hits are state when the window starts at a
  tick where their block does not hit (see :mod:`blocks.analysis.state_vector`).
* The derivative is a central finite difference with the step
  h_i = eps^(1/3)·max(1, |x_i|) ≈ 6e-6·max(1, |x_i|), which balances the
  O(h²) truncation error against the eps/h round-off of the map. A complex
  step would be exact but cannot pass through the engine's Python-float kernels
  (``math`` functions refuse complex numbers); the exact derivative of a traced
  program (:mod:`blocks.engine.trace.jacobian`) serves continuous loops, whose
  right-hand side is such a program, but not a window with opaque blocks or the
  solver's adaptive steps inside.
* The one-sided differences come for free; where they disagree (a contact that
  opens within the step, a saturation at its limit) the map is not smooth at
  that point and the state is listed in ``nonsmooth``.
"""

from __future__ import annotations

import math

import control
import numpy as np

from blocks.analysis.loop_linearization import LoopLinearization
from blocks.analysis.state_vector import copy_state, layout_for
from blocks.engine.diagram import Diagram
from blocks.engine.simulator import RunState, Simulator
from blocks.errors import DiagramError, SimulationError

#: Relative finite-difference step: the cube root of the float epsilon.
RELATIVE_STEP = float(np.finfo(float).eps) ** (1.0 / 3.0)

#: One-sided differences that disagree by more than this (relative) mark a kink.
KINK_TOLERANCE = 1e-3


def run_state_at(
    diagram: Diagram | Simulator,
    *,
    at: float | None = None,
    state: RunState | None = None,
    base_step: float | None = None,
) -> tuple[Simulator, RunState]:
    """The simulator of ``diagram`` and a copy of the run state to linearize around.

    Exactly one of ``at`` (s: the run is advanced from its initial state to the
    nearest tick) and ``state`` (an operating point of this diagram) is given.
    """
    sim = diagram if isinstance(diagram, Simulator) else Simulator(diagram, base_step=base_step)
    for name, block in sim.diagram.blocks.items():
        if not getattr(block, "linearizable", True):
            raise DiagramError(
                f"block {name!r} ({block.type_name or type(block).__name__}) keeps its state "
                "outside the engine's run state and cannot be linearized",
                block=name,
            )
    if sim.members is not None:
        raise DiagramError(
            f"linearization needs a single run; the diagram carries {sim.members} members "
            "(give each parameter one value)"
        )
    if (at is None) == (state is None):
        raise SimulationError("give exactly one of at= (a time of the run) or state=")
    if state is None:
        if not (at >= 0) or not math.isfinite(at):
            raise SimulationError(f"the time to linearize at must be >= 0 s, got {at!r}")
        state = sim.initial_state()
        sim.advance(state, round(at / sim.base_step))
    start = copy_state(state)
    startup = len(sim.plan.startup)
    if start.k < startup:
        raise SimulationError(
            f"t = {start.k * sim.base_step:g} s is before every block has started "
            f"(offsets end at t = {startup * sim.base_step:g} s); linearize later"
        )
    return sim, start


def linearize_loop(
    diagram: Diagram | Simulator,
    *,
    at: float | None = None,
    state: RunState | None = None,
    base_step: float | None = None,
    relative_step: float = RELATIVE_STEP,
) -> LoopLinearization:
    """Linearize the sampled closed loop of ``diagram`` at time ``at`` of its run (s).

    Either ``at`` (the run from the initial state is advanced to the tick
    nearest ``at``) or ``state`` (an operating point: a run state of this
    diagram, e.g. reached in another run or built with
    :meth:`StateLayout.unflatten`) is given. A run that fails on the way raises
    its :class:`SimulationError`. ``relative_step`` scales the finite-difference
    step (h_i = relative_step · max(1, |x_i|)); the default is eps^(1/3).
    """
    if not (0 < relative_step < 1):
        raise SimulationError(f"relative_step must lie in (0, 1), got {relative_step!r}")
    sim, start = run_state_at(diagram, at=at, state=state, base_step=base_step)
    window = sim.plan.hyperperiod
    layout = layout_for(sim, start.k)
    x0 = layout.flatten(start)

    def window_map(x: np.ndarray) -> np.ndarray:
        run = layout.unflatten(x, start)
        if sim.continuous is not None:
            sim.reset_solver()  # the step size must not carry over from the last evaluation
        sim.advance(run, start.k + window)
        return layout.flatten(run)

    f0 = window_map(x0)
    n = x0.size
    A = np.zeros((n, n))
    steps = relative_step * np.maximum(1.0, np.abs(x0))
    nonsmooth = []
    names = layout.names
    for i in range(n):
        h = steps[i]
        plus, minus = x0.copy(), x0.copy()
        plus[i] += h
        minus[i] -= h
        h_eff = plus[i] - minus[i]  # the step as the floats represent it
        f_plus, f_minus = window_map(plus), window_map(minus)
        A[:, i] = (f_plus - f_minus) / h_eff
        forward, backward = (f_plus - f0) / (plus[i] - x0[i]), (f0 - f_minus) / (x0[i] - minus[i])
        scale = np.max(np.abs(A[:, i]), initial=0.0) + 1e-8
        if np.max(np.abs(forward - backward), initial=0.0) > KINK_TOLERANCE * scale:
            nonsmooth.append(names[i])
    system = control.ss(
        A,
        np.zeros((n, 0)),
        np.zeros((0, n)),
        np.zeros((0, 0)),
        window * sim.base_step,
        states=names,
        name=f"{sim.diagram.name}_loop",
    )
    return LoopLinearization(
        system=system,
        tick=start.k,
        time=start.k * sim.base_step,
        base_step=sim.base_step,
        period_ticks=window,
        layout=layout,
        operating_point=x0,
        steps=steps,
        nonsmooth=nonsmooth,
    )
