"""Trim: the states and inputs of a selection where its updates (or derivatives) vanish.

The unknowns are the selection's kept states x and its inputs u, less those
given a value (the *fixed* ones: known states, known inputs). The equations are

* for every kept state, (x⁺ − x)/T = 0 for a discrete selection (the update
  leaves the state where it is; divided by the period T, so that the residual
  is a rate, per s, as for a continuous one) or dx/dt = 0 for a continuous one;
* for every output target, y_j − target_j = 0.

They are solved by ``scipy.optimize.least_squares`` (Levenberg–Marquardt when
there are at least as many equations as unknowns, else the trust-region
reflective method, which then finds a solution near the start) from the
operating point given (the run at a time, or the initial state), with the
exact Jacobian of the traced program
(:mod:`blocks.analysis.selection_trace`): the same program the linearization
differentiates. The trim has converged when every residual is within
``tolerance`` (absolute, times max(1, the size of the terms it compares));
otherwise :class:`~blocks.analysis.errors.TrimError` says so, with the largest
residual and what it is.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from blocks.analysis.errors import LinearizationError, TrimError
from blocks.analysis.operating_point import OperatingPoint
from blocks.analysis.selection_trace import Evaluation, SelectionProgram, evaluate_at

#: Default bound on every residual (in its own units: a rate per s, or the output's unit).
TOLERANCE = 1e-9


@dataclass(frozen=True)
class Target:
    """An output component held at ``value``: flat value index ``index``, named ``name``."""

    name: str
    index: int
    value: float


@dataclass(frozen=True)
class TrimResult:
    """The trimmed point, the residual of each equation there, and how it was found."""

    point: OperatingPoint
    residuals: dict[str, float]
    free: list[str]
    fixed: dict[str, float]
    targets: dict[str, float]
    evaluations: int

    @property
    def largest_residual(self) -> float:
        """max |residual| (0 with no equation)."""
        return max((abs(r) for r in self.residuals.values()), default=0.0)

    def to_json(self) -> dict:
        """The trim as plain data."""
        return {
            "free": self.free,
            "fixed": self.fixed,
            "targets": self.targets,
            "residuals": self.residuals,
            "largest_residual": self.largest_residual,
            "evaluations": self.evaluations,
        }


def trim(
    traced: SelectionProgram,
    start: OperatingPoint,
    *,
    states: Mapping[int, float] | None = None,
    inputs: Mapping[int, float] | None = None,
    targets: list[Target] | tuple[Target, ...] = (),
    tolerance: float = TOLERANCE,
    max_evaluations: int | None = None,
) -> TrimResult:
    """Trim ``traced``'s selection from ``start``.

    ``states`` (position in ``selection.states`` → value) and ``inputs`` (input
    component → value) are fixed; ``targets`` hold outputs. TrimError when it
    does not converge, or when an evaluation fails on the way (the message says
    where).
    """
    if not (tolerance > 0):
        raise TrimError(f"the trim's tolerance must be positive, got {tolerance!r}")
    selection = traced.selection
    states, inputs = dict(states or {}), dict(inputs or {})
    n, m = len(selection.states), selection.input_count
    point = start.replaced(selection, states, inputs)
    x0, u0 = point.states_of(selection), point.inputs.copy()
    free_x = [i for i in range(n) if i not in states]
    free_u = [k for k in range(m) if k not in inputs]
    period = selection.dt if selection.kind == "discrete" else 1.0
    rate = selection.kind in ("discrete", "continuous")
    nodes = [target.index for target in targets]
    extra = [traced.computed[j] for j in nodes]
    wanted = np.array([target.value for target in targets], dtype=float)
    count = [0]

    def split(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, u = x0.copy(), u0.copy()
        x[free_x] = z[: len(free_x)]
        u[free_u] = z[len(free_x) :]
        return x, u

    def at(z: np.ndarray) -> tuple[np.ndarray, Evaluation]:
        count[0] += 1
        x, u = split(z)
        ev = evaluate_at(traced, point, x, u, extra)
        parts = []
        if rate:
            parts.append((ev.f - x) / period if selection.kind == "discrete" else ev.f)
        parts.append(ev.extra - wanted)
        return np.concatenate(parts), ev

    def residual(z: np.ndarray) -> np.ndarray:
        r, _ = at(z)
        return np.where(np.isfinite(r), r, 1e300)

    def jacobian(z: np.ndarray) -> np.ndarray:
        _, ev = at(z)
        rows = []
        if rate:
            if selection.kind == "discrete":
                full = np.hstack([(ev.A - np.eye(n)) / period, ev.B / period])
            else:
                full = np.hstack([ev.A, ev.B])
            rows.append(full)
        rows.append(ev.extra_rows)
        J = np.vstack(rows)
        return J[:, free_x + [n + k for k in free_u]]

    z0 = np.concatenate([x0[free_x], u0[free_u]])
    names = _equation_names(traced, targets, rate)
    scale = _scales(x0, wanted, rate)
    try:
        if z0.size:
            equations = len(names)
            method = "lm" if equations >= z0.size else "trf"
            budget = max_evaluations or 100 * (z0.size + 1)
            found = least_squares(
                residual,
                z0,
                jac=jacobian,
                method=method,
                xtol=1e-15,
                ftol=1e-15,
                gtol=1e-15,
                max_nfev=budget,
            )
            z = found.x
        else:
            z = z0
        r, _ = at(z)
    except LinearizationError as exc:
        raise TrimError(f"the trim of {selection.label} failed on the way: {exc}") from None
    except (ValueError, ArithmeticError) as exc:
        raise TrimError(f"the trim of {selection.label} failed: {exc}") from None
    x, u = split(z)
    trimmed = point.replaced(selection, dict(enumerate(x)), dict(enumerate(u)), source="trim")
    residuals = {name: float(v) for name, v in zip(names, r, strict=True)}
    bad = [
        (abs(v), name)
        for name, v, s in zip(names, r, scale, strict=True)
        if not (abs(v) <= tolerance * s)
    ]
    if bad:
        worst, name = max(bad, key=lambda item: (np.nan_to_num(item[0], nan=np.inf), item[1]))
        raise TrimError(
            f"the trim of {selection.label} did not converge after {count[0]} evaluations: "
            f"{len(bad)} of {len(names)} equations are off, the largest by {worst:.3g} "
            f"({name}); the targets may not be reachable together, or give a start nearer "
            "to a solution (--at T, --state, --input)",
            residual=float(worst),
        )
    in_names = selection.input_names
    return TrimResult(
        point=trimmed,
        residuals=residuals,
        free=[selection.state_names[i] for i in free_x] + [in_names[k] for k in free_u],
        fixed={selection.state_names[i]: float(v) for i, v in states.items()}
        | {in_names[k]: float(v) for k, v in inputs.items()},
        targets={target.name: target.value for target in targets},
        evaluations=count[0],
    )


def _equation_names(traced: SelectionProgram, targets, rate: bool) -> list[str]:
    selection = traced.selection
    names = []
    if rate:
        what = "(update - state)/T" if selection.kind == "discrete" else "d/dt"
        names = [f"{what} of {s}" for s in selection.state_names]
    return names + [f"{target.name} - {target.value:g}" for target in targets]


def _scales(x0: np.ndarray, wanted: np.ndarray, rate: bool) -> np.ndarray:
    """max(1, the size of the state or target) of each equation: its tolerance's scale."""
    parts = [np.maximum(1.0, np.abs(x0))] if rate else []
    parts.append(np.maximum(1.0, np.abs(wanted)))
    return np.concatenate(parts)
