"""The result of a continuous closed-loop linearization: dy/dt = A y, its poles and modes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import numpy as np

from blocks.analysis.modes import Mode, continuous_mode, format_complex

#: How A was found, as the report words it.
METHODS = {
    "exact": "the exact Jacobian of the traced right-hand side",
    "finite differences": "central finite differences of the right-hand side",
}


@dataclass
class ContinuousLinearization:
    """The linearized continuous loop around one point of a run.

    ``system`` is the autonomous continuous python-control StateSpace
    dy/dt = A y (dt = 0), A = ∂f/∂y, with the continuous state components of
    the diagram as states, named ``block.state[i]``; ``time`` (s) and ``tick`` the
    point; ``operating_point`` y there; ``method`` ``exact`` (forward-mode
    derivative of the traced right-hand side) or ``finite differences``, with
    ``note`` saying why the exact one could not be had; ``held_modes`` the
    discrete components of continuous blocks (constant between events, so not
    states of the linearization) and their values; ``nonsmooth`` the states
    where one-sided differences disagree (finite differences only).
    """

    system: control.StateSpace
    tick: int
    time: float
    base_step: float
    operating_point: np.ndarray
    method: str
    note: str | None = None
    held_modes: dict[str, float] = field(default_factory=dict)
    nonsmooth: list[str] = field(default_factory=list)

    @property
    def A(self) -> np.ndarray:
        """∂f/∂y, 1/s."""
        return np.asarray(self.system.A, dtype=float)

    @property
    def names(self) -> list[str]:
        """State names, ``block.state[i]``, in the order of y."""
        return list(self.system.state_labels)

    def poles(self) -> np.ndarray:
        """The closed-loop poles s, 1/s (eigenvalues of A)."""
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, dtype=complex)

    def modes(self) -> list[Mode]:
        """The poles with their ωn and ζ, slowest first (as the sampled loop's table)."""
        return sorted(
            (continuous_mode(s) for s in self.poles()), key=lambda m: (-m.s.real, m.s.imag)
        )

    def unstable(self) -> list[Mode]:
        """The modes with Re s ≥ 0."""
        return [m for m in self.modes() if m.s.real >= 0.0]

    def dominant_states(self) -> list[str]:
        """For each mode (in :meth:`modes` order), the state that participates most in it."""
        return dominant_states(self.A, [m.pole for m in self.modes()], self.names)

    def table(self) -> str:
        """The closed-loop poles s with ωn, ζ and the dominant state, unstable ones marked."""
        lines = [
            f"Closed-loop poles of the continuous loop at t = {self.time:g} s "
            f"(tick {self.tick}), {len(self.names)} continuous states",
            f"  A = df/dy: {METHODS[self.method]}" + (f" ({self.note})" if self.note else ""),
            f"  {'':2}{'pole s (1/s)':>30}  {'wn (rad/s)':>11}  {'zeta':>9}  dominant state",
        ]
        for mode, state in zip(self.modes(), self.dominant_states(), strict=True):
            mark = "!!" if mode.s.real >= 0.0 else "  "
            lines.append(
                f"  {mark}{format_complex(mode.pole, 10):>30}  {mode.natural_frequency:11.5g}  "
                f"{mode.damping:9.5f}  {state}"
            )
        n_bad = len(self.unstable())
        lines.append(
            f"  {n_bad} pole(s) on or right of the imaginary axis (marked !!)"
            if n_bad
            else "  all poles in the left half plane: the linearized loop is stable"
        )
        if self.held_modes:
            held = ", ".join(f"{name} = {v:g}" for name, v in self.held_modes.items())
            lines.append(f"  held modes (constant between events): {held}")
        if self.nonsmooth:
            lines.append(
                "  warning: the right-hand side is not smooth here in " + ", ".join(self.nonsmooth)
            )
        return "\n".join(lines)

    def to_json(self) -> dict:
        """The linearization as plain data: how it was found, the poles, the state names and A."""
        return {
            "kind": "continuous",
            "method": self.method,
            "method_description": METHODS[self.method],
            "note": self.note,
            "time": self.time,
            "tick": self.tick,
            "base_step": self.base_step,
            "dt": 0.0,
            "states": self.names,
            "poles": [
                {**m.to_json(discrete=False), "dominant_state": s}
                for m, s in zip(self.modes(), self.dominant_states(), strict=True)
            ],
            "unstable": len(self.unstable()),
            "held_modes": self.held_modes,
            "nonsmooth": self.nonsmooth,
            "A": self.A.tolist(),
            "operating_point": self.operating_point.tolist(),
        }


def dominant_states(A: np.ndarray, poles: Sequence[complex], names: Sequence[str]) -> list[str]:
    """For each of ``poles``, the state with the largest participation |v_ij w_ji| in it.

    The participation factor (right and left eigenvectors) does not depend on
    the units of the states, unlike the eigenvector alone.
    """
    if not A.size:
        return []
    values, right = np.linalg.eig(A)
    try:
        left = np.linalg.inv(right)
    except np.linalg.LinAlgError:
        left = np.linalg.pinv(right)
    out = []
    for pole in poles:
        j = int(np.argmin(np.abs(values - pole)))
        participation = np.abs(right[:, j] * left[j, :])
        out.append(names[int(np.argmax(participation))])
    return out
