"""How a run integrates its continuous states: the method and its tolerances."""

from __future__ import annotations

import math
from dataclasses import dataclass

from blocks.errors import ParameterError

#: The methods: explicit Runge–Kutta inside the engine (also in compiled code), and
#: scipy's implicit methods for stiff problems (interpreted only).
SOLVER_METHODS = ("dopri5", "dop853", "rk4", "radau", "bdf")
#: Methods integrated by scipy.integrate.solve_ivp rather than the engine's own stepper.
SCIPY_METHODS = {"radau": "Radau", "bdf": "BDF"}


@dataclass(frozen=True)
class SolverOptions:
    """The continuous solver of a run.

    Parameters
    ----------
    method
        ``dopri5`` (Dormand–Prince 5(4), the default), ``dop853`` (8(5,3)),
        ``rk4`` (classical Runge–Kutta, fixed step), or scipy's implicit
        ``radau`` / ``bdf`` for stiff problems.
    rtol, atol
        Relative and absolute tolerance of the local error, per state component
        (atol in the component's unit).
    max_step
        The largest step, s. A tick ends a step only where the continuous part's inputs
        or state may change there (:mod:`blocks.engine.continuous.carry`).
    step
        The fixed step of ``rk4``, s; by default the base step (one step per tick).
    max_steps
        Steps the solver may take in one tick interval before the run stops.
    """

    method: str = "dopri5"
    rtol: float = 1e-6
    atol: float = 1e-9
    max_step: float = math.inf
    step: float | None = None
    max_steps: int = 100_000

    def __post_init__(self) -> None:
        if self.method not in SOLVER_METHODS:
            raise ParameterError(
                f"solver method must be one of {', '.join(SOLVER_METHODS)}, got {self.method!r}"
            )
        for name in ("rtol", "atol", "max_step"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not value > 0:
                raise ParameterError(f"solver {name} must be a positive number, got {value!r}")
        if self.rtol < 1e-14:
            raise ParameterError(
                f"solver rtol {self.rtol!r} is below what float64 resolves (1e-14)"
            )
        if self.step is not None and not (
            isinstance(self.step, (int, float)) and math.isfinite(self.step) and self.step > 0
        ):
            raise ParameterError(f"solver step must be a positive number, got {self.step!r}")
        if not isinstance(self.max_steps, int) or self.max_steps < 1:
            raise ParameterError(
                f"solver max_steps must be a positive integer, got {self.max_steps!r}"
            )

    @property
    def in_engine(self) -> bool:
        """Whether the engine's own stepper integrates (else scipy's implicit method)."""
        return self.method not in SCIPY_METHODS

    def metadata(self) -> dict:
        """What metadata.json records of the solver."""
        return {
            "method": self.method,
            "rtol": self.rtol,
            "atol": self.atol,
            "max_step": None if math.isinf(self.max_step) else self.max_step,
            "step": self.step,
        }
