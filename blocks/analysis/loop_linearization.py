"""The result of a closed-loop linearization: the linearized sampled loop and its poles."""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from blocks.analysis.modes import Mode, discrete_mode, format_complex
from blocks.analysis.state_vector import StateLayout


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
