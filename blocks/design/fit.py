"""Fitting: the parameter values whose run reproduces measured signals, with confidence intervals.

The residuals are r_i(p) = y(t_i; p) − m_i over every measured sample i of every
fitted signal (the model's rows interpolated linearly at the measurement's
times, each signal divided by its measured RMS so that signals of other units
weigh alike), and the fit is ``scipy.optimize.least_squares`` (trust region
reflective, within optional bounds) with the Jacobian J = ∂r/∂p from the run's
sensitivities (:mod:`blocks.design.sensitivity`), interpolated as the values are.

At the solution, with n residuals and k parameters, σ² = |r|²/(n − k) estimates
the noise variance and C = σ²·(JᵀJ)⁻¹ the covariance of the estimate (the
Gauss–Newton approximation, for noise that is independent, of equal variance
per signal, and small enough that the model is linear over the interval); the
confidence interval of p_j is p_j ± t·√C_jj, t the two-sided quantile of
Student's t with n − k degrees of freedom (95 % by default). A residual that
does not depend on a parameter (a singular JᵀJ) makes its interval infinite, and
the result says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from blocks.design.errors import DesignError
from blocks.design.sensitivity import Sensitivities, SensitivityResults
from blocks.errors import SimulationError


@dataclass(frozen=True)
class Measured:
    """One measured signal: its times (s, increasing), its values, and what it is compared
    with: ``signal`` (``block.port``) component ``component`` of the run."""

    signal: str
    component: int
    t: np.ndarray
    values: np.ndarray
    label: str = ""

    @property
    def name(self) -> str:
        """``block.port[i]``."""
        return f"{self.signal}[{self.component}]"


@dataclass
class FitResult:
    """The fitted values, their standard errors and confidence intervals, and the fit's path.

    ``interval[j]`` is (low, high) of the ``level`` confidence interval of parameter j;
    ``sigma`` the residuals' estimated standard deviation (in units of each signal's RMS);
    ``covariance`` σ²(JᵀJ)⁻¹ in the parameters' units.
    """

    names: tuple[str, ...]
    start: np.ndarray
    values: np.ndarray
    standard_errors: np.ndarray
    interval: np.ndarray
    level: float
    covariance: np.ndarray
    sigma: float
    cost_start: float
    cost: float
    residuals: int
    message: str
    history: list[dict] = field(default_factory=list)
    runs: int = 0
    start_run: SensitivityResults | None = field(default=None, repr=False)
    run: SensitivityResults | None = field(default=None, repr=False)


Progress = Callable[[str], None]


def fit(
    study: Sensitivities,
    duration: float,
    measured: Sequence[Measured],
    start: Sequence[float] | None = None,
    lower: Sequence[float] | None = None,
    upper: Sequence[float] | None = None,
    *,
    level: float = 0.95,
    max_runs: int = 100,
    tolerance: float = 1e-10,
    progress: Progress | None = None,
) -> FitResult:
    """Fit ``study``'s parameters to ``measured`` from ``start`` (default the diagram's values)."""
    from scipy import optimize, stats

    names = study.names
    k = len(names)
    x0 = np.asarray(study.nominal if start is None else start, dtype=float)
    lo = np.full(k, -np.inf) if lower is None else np.asarray(lower, dtype=float)
    hi = np.full(k, np.inf) if upper is None else np.asarray(upper, dtype=float)
    _check(names, x0, lo, hi, measured, level)
    n = sum(m.t.size for m in measured)
    if n <= k:
        raise DesignError(f"{n} measured samples cannot determine {k} parameters: give more")
    weights = [_rms(m.values) for m in measured]
    runs: dict[bytes, tuple[np.ndarray, np.ndarray, SensitivityResults]] = {}
    history: list[dict] = []

    def evaluate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, SensitivityResults]:
        key = np.asarray(x, dtype=float).tobytes()
        if key not in runs:
            try:
                run = study.run(duration, x)
            except SimulationError as exc:
                point = ", ".join(f"{a} = {b:.6g}" for a, b in zip(names, x, strict=True))
                raise DesignError(f"the run at {point} failed: {exc}") from exc
            r, J = _residuals(run, measured, weights, duration)
            runs[key] = (r, J, run)
            cost = 0.5 * float(r @ r)
            point = dict(zip(names, np.asarray(x, dtype=float).tolist(), strict=True))
            history.append({"run": len(runs), "cost": cost, "values": point})
            if progress is not None:
                values = ", ".join(f"{a} = {b:.6g}" for a, b in point.items())
                progress(f"run {len(runs)}: cost {cost:.6g}; {values}")
        return runs[key]

    r0, _, start_run = evaluate(x0)
    solution = optimize.least_squares(
        lambda x: evaluate(x)[0],
        x0,
        jac=lambda x: evaluate(x)[1],
        bounds=(lo, hi),
        method="trf",
        x_scale="jac",
        xtol=tolerance,
        ftol=tolerance,
        gtol=tolerance,
        max_nfev=max_runs,
    )
    x = solution.x
    r, J, run = evaluate(x)
    dof = n - k
    sigma2 = float(r @ r) / dof
    try:
        covariance = sigma2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        covariance = np.full((k, k), np.inf)
    errors = np.sqrt(np.where(np.diag(covariance) >= 0, np.diag(covariance), np.inf))
    quantile = float(stats.t.ppf(0.5 + level / 2, dof))
    interval = np.stack([x - quantile * errors, x + quantile * errors], axis=1)
    message = solution.message
    if not np.all(np.isfinite(errors)):
        message += "; the data do not determine every parameter (JᵀJ is singular)"
    return FitResult(
        names,
        x0,
        x,
        errors,
        interval,
        level,
        covariance,
        math.sqrt(sigma2),
        0.5 * float(r0 @ r0),
        0.5 * float(r @ r),
        n,
        message,
        history,
        len(runs),
        start_run,
        run,
    )


def _check(names, x0, lo, hi, measured, level) -> None:
    if not 0 < level < 1:
        raise DesignError(f"the confidence level is between 0 and 1, got {level!r}")
    if not measured:
        raise DesignError("name at least one measured signal to fit")
    for name, x, a, b in zip(names, x0, lo, hi, strict=True):
        if not a < b:
            raise DesignError(f"parameter {name!r}: its lower bound {a:g} is not below {b:g}")
        if not a <= x <= b:
            raise DesignError(f"parameter {name!r}: its start {x:g} is outside [{a:g}, {b:g}]")
    for m in measured:
        if m.t.ndim != 1 or m.t.size != m.values.size or m.t.size < 1:
            raise DesignError(f"{m.name}: the measured times and values differ in length")
        if not np.all(np.isfinite(m.t)) or not np.all(np.isfinite(m.values)):
            raise DesignError(f"{m.name}: a measured time or value is not a finite number")
        if np.any(np.diff(m.t) <= 0):
            raise DesignError(f"{m.name}: the measured times do not increase")


def _rms(values: np.ndarray) -> float:
    rms = float(np.sqrt(np.mean(np.square(values))))
    return rms if rms > 0 else 1.0


def _residuals(
    run: SensitivityResults, measured: Sequence[Measured], weights: Sequence[float], duration: float
) -> tuple[np.ndarray, np.ndarray]:
    """The weighted residuals and their Jacobian (samples × parameters)."""
    parts, rows = [], []
    for m, w in zip(measured, weights, strict=True):
        if m.signal not in run.derivatives:
            known = ", ".join(run.derivatives)
            raise DesignError(f"{m.name} is not recorded by the diagram (it records {known})")
        times = run.results.times[m.signal]
        y = run[m.signal]
        if m.component >= y.shape[1]:
            raise DesignError(f"{m.signal} has width {y.shape[1]}: no component [{m.component}]")
        if m.t[0] < times[0] - 1e-12 or m.t[-1] > times[-1] + 1e-12:
            raise DesignError(
                f"{m.name}: the measurement spans {m.t[0]:g} to {m.t[-1]:g} s, beyond the "
                f"run's {times[0]:g} to {times[-1]:g} s (duration {duration:g} s)"
            )
        model = np.interp(m.t, times, y[:, m.component])
        slopes = run.derivative(m.signal)[:, m.component, :]
        J = np.stack([np.interp(m.t, times, slopes[:, j]) for j in range(slopes.shape[1])], 1)
        parts.append((model - m.values) / w)
        rows.append(J / w)
    return np.concatenate(parts), np.concatenate(rows, axis=0)
