"""Closed-loop linearization of the sampled loop: the Jacobian of the diagram's tick map.

A diagram run by the simulator is a discrete-time system on the flat vector x
of all block states (continuous plants are integrated over the tick inside
their blocks): x[k+1] = f_k(x[k]). Around a point of a run, at tick k, the
map over one window of N ticks, x[k+N] = F(x[k]), has the Jacobian
A = dF/dx; its eigenvalues are the closed-loop poles of the digital loop, and
``control.ss(A, ...)`` with dt = N·base_step is the linearized loop.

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
  (``math`` functions refuse complex numbers), and an automatic derivative
  would need every block's kernel rewritten.
* The one-sided differences come for free; where they disagree (a contact that
  opens within the step, a saturation at its limit) the map is not smooth at
  that point and the state is listed in ``nonsmooth``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from blocks.analysis.modes import Mode, discrete_mode, format_complex
from blocks.analysis.state_vector import StateLayout, copy_state, layout_for
from blocks.engine.diagram import Diagram
from blocks.engine.simulator import RunState, Simulator
from blocks.errors import SimulationError

#: Relative finite-difference step: the cube root of the float epsilon.
RELATIVE_STEP = float(np.finfo(float).eps) ** (1.0 / 3.0)

#: One-sided differences that disagree by more than this (relative) mark a kink.
KINK_TOLERANCE = 1e-3


@dataclass
class LoopLinearization:
    """The linearized sampled loop around one point of a run.

    ``system`` is the autonomous discrete python-control StateSpace
    x[j+1] = A x[j] with ``dt = period_ticks * base_step`` and states named
    after the blocks; ``tick`` and ``time`` (s) the start of the window;
    ``operating_point`` the flat state there; ``steps`` the finite-difference
    step of each state; ``nonsmooth`` the states where the map has a kink.
    """

    system: control.StateSpace
    tick: int
    time: float
    base_step: float
    period_ticks: int
    layout: StateLayout
    operating_point: np.ndarray
    steps: np.ndarray
    nonsmooth: list[str] = field(default_factory=list)

    @property
    def A(self) -> np.ndarray:
        """The Jacobian of the window map, dx[k+N]/dx[k]."""
        return np.asarray(self.system.A, dtype=float)

    @property
    def dt(self) -> float:
        """Sample period of the linearized loop, s (the hyperperiod)."""
        return self.period_ticks * self.base_step

    @property
    def names(self) -> list[str]:
        """State names, ``block.state[i]``, in the order of the vector."""
        return self.layout.names

    def poles(self) -> np.ndarray:
        """The closed-loop poles z (eigenvalues of A)."""
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, dtype=complex)

    def modes(self) -> list[Mode]:
        """The poles with their equivalent s = ln(z)/dt, ωn and ζ, slowest first."""
        return sorted(
            (discrete_mode(z, self.dt) for z in self.poles()),
            key=lambda m: (-abs(m.pole), m.s.imag),
        )

    def unstable(self) -> list[Mode]:
        """The modes with |z| ≥ 1."""
        return [m for m in self.modes() if abs(m.pole) >= 1.0]

    def dominant_states(self) -> list[str]:
        """For each mode (in :meth:`modes` order), the state that participates most in it.

        The participation of state i in mode j is |v_ij w_ji| (right and left
        eigenvectors), which does not depend on the units of the states, unlike
        the eigenvector alone: a mode of the impedance filter that merely drives
        the arm is still the filter's.
        """
        if not self.A.size:
            return []
        values, right = np.linalg.eig(self.A)
        try:
            left = np.linalg.inv(right)
        except np.linalg.LinAlgError:
            left = np.linalg.pinv(right)
        names = self.names
        out = []
        for mode in self.modes():
            j = int(np.argmin(np.abs(values - mode.pole)))
            participation = np.abs(right[:, j] * left[j, :])
            out.append(names[int(np.argmax(participation))])
        return out

    def table(self) -> str:
        """The closed-loop poles as z and as equivalent s, unstable ones marked."""
        lines = [
            f"Closed-loop poles of the sampled loop at t = {self.time:g} s "
            f"(tick {self.tick}), window {self.period_ticks} tick(s) = {self.dt:g} s, "
            f"{len(self.names)} states",
            f"  {'':2}{'pole z':>30}  {'|z|':>12}  {'equivalent s = ln(z)/T':>28}  "
            f"{'wn (rad/s)':>11}  {'zeta':>9}  dominant state",
        ]
        for mode, state in zip(self.modes(), self.dominant_states(), strict=True):
            mark = "!!" if abs(mode.pole) >= 1.0 else "  "
            lines.append(
                f"  {mark}{format_complex(mode.pole, 10):>30}  {abs(mode.pole):12.9f}  "
                f"{format_complex(mode.s):>28}  {mode.natural_frequency:11.5g}  "
                f"{mode.damping:9.5f}  {state}"
            )
        n_bad = len(self.unstable())
        lines.append(
            f"  {n_bad} pole(s) on or outside the unit circle (marked !!)"
            if n_bad
            else "  all poles inside the unit circle: the linearized loop is stable"
        )
        if self.nonsmooth:
            lines.append(
                "  warning: the tick map is not smooth here in " + ", ".join(self.nonsmooth)
            )
        return "\n".join(lines)

    def to_json(self) -> dict:
        """The linearization as plain data: the poles, the state names and A."""
        return {
            "time": self.time,
            "tick": self.tick,
            "base_step": self.base_step,
            "period_ticks": self.period_ticks,
            "dt": self.dt,
            "states": self.names,
            "poles": [
                {**m.to_json(discrete=True), "dominant_state": s}
                for m, s in zip(self.modes(), self.dominant_states(), strict=True)
            ],
            "unstable": len(self.unstable()),
            "nonsmooth": self.nonsmooth,
            "A": self.A.tolist(),
            "operating_point": self.operating_point.tolist(),
        }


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
    if sim.members is not None:
        raise SimulationError("linearization needs a single run; the diagram carries members")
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
) -> LoopLinearization:
    """Linearize the sampled closed loop of ``diagram`` at time ``at`` of its run (s).

    Either ``at`` (the run from the initial state is advanced to the tick
    nearest ``at``) or ``state`` (an operating point: a run state of this
    diagram, e.g. reached in another run or built with
    :meth:`StateLayout.unflatten`) is given. A run that fails on the way raises
    its :class:`SimulationError`.
    """
    sim, start = run_state_at(diagram, at=at, state=state, base_step=base_step)
    window = sim.plan.hyperperiod
    layout = layout_for(sim, start.k)
    x0 = layout.flatten(start)

    def window_map(x: np.ndarray) -> np.ndarray:
        run = layout.unflatten(x, start)
        sim.advance(run, start.k + window)
        return layout.flatten(run)

    f0 = window_map(x0)
    n = x0.size
    A = np.zeros((n, n))
    steps = RELATIVE_STEP * np.maximum(1.0, np.abs(x0))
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
