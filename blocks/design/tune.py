"""Tuning: the parameter values that minimize a metric of the run, subject to others.

The problem is

    minimize  c(p)   subject to  g_i(p) <= 0,  lower <= p <= upper,

where the cost c and the constraints g_i are metrics of a run
(:mod:`blocks.sweep.metrics`; a constraint is written ``metric <= bound`` or
``metric >= bound``), solved by ``scipy.optimize.minimize`` (SLSQP, or
trust-constr) with their exact gradients: one run with sensitivities gives a
metric and its gradient at once (:mod:`blocks.design.metrics`), and an evaluation
is kept for the optimizer's calls at the same point. The optimizer works on the
parameters scaled to [0, 1] over their bounds and on the cost relative to its
value at the start, so that one tolerance fits gains of any size.

Every point evaluated is kept: the result is the best feasible one seen (the
lowest cost among those whose constraints hold), not whatever point the optimizer
stopped at; the search stops when that best point has not improved (by the
tolerance, relative) for :data:`STALL` iterations in a row, as it does near a
constraint on a max, whose gradient jumps from row to row. When no point beats
the start (or the optimizer could not move), the result says so and is the start
point itself, unchanged. A run that fails at some point (a diverging loop) ends the
search there with the best point before it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from blocks.design.errors import DesignError
from blocks.design.metrics import metric_gradient
from blocks.design.sensitivity import Sensitivities, SensitivityResults
from blocks.errors import SimulationError
from blocks.expressions import Expression, ExpressionError
from blocks.expressions.nodes import Bin, Compare
from blocks.sweep.metrics import parse_metric

METHODS = ("SLSQP", "trust-constr")
#: A constraint holds when its value (metric − bound, ≤ 0 when met) is at most this, relative
#: to the bound (absolute for a bound of 0).
FEASIBILITY = 1e-6


@dataclass(frozen=True)
class Constraint:
    """``metric <= bound`` or ``metric >= bound``: ``value`` is metric − bound (≤ 0 when met,
    its sign turned for ``>=``), ``scale`` the bound's size (1 for a bound of 0)."""

    text: str
    value: Expression
    sense: str
    scale: float


def parse_constraint(text: str) -> Constraint:
    """``"max(abs(arm.F[0])) <= 40"`` as a :class:`Constraint`; ExpressionError if it is none."""
    expression = parse_metric(text)
    tree = expression.tree
    if not isinstance(tree, Compare) or len(tree.ops) != 1 or tree.ops[0] in ("==", "!="):
        raise ExpressionError(
            "a constraint is one comparison of a metric with a bound, metric <= bound or "
            "metric >= bound",
            text=text,
        )
    left, right = tree.operands
    upper = tree.ops[0] in ("<", "<=")
    difference = Bin("-", left, right) if upper else Bin("-", right, left)
    scale = _bound_scale(right) if _bound_scale(right) != 1.0 else _bound_scale(left)
    return Constraint(text, Expression(difference), "<=" if upper else ">=", scale)


def _bound_scale(node: Any) -> float:
    from blocks.expressions.nodes import Num

    if isinstance(node, Num) and node.value != 0 and math.isfinite(node.value):
        return abs(node.value)
    return 1.0


@dataclass
class Evaluation:
    """One point: the values, the cost, each constraint's value (≤ 0 met), and the gradients."""

    values: np.ndarray
    cost: float
    constraints: np.ndarray
    cost_gradient: np.ndarray
    constraint_gradients: np.ndarray
    run: SensitivityResults = field(repr=False)

    def violation(self, scales: np.ndarray) -> float:
        """The largest violation of a constraint, relative to its bound (0: all hold)."""
        if not self.constraints.size:
            return 0.0
        return float(max(0.0, np.max(self.constraints / scales)))


@dataclass
class TuneResult:
    """What a tuning found: ``best`` (the start itself when nothing better was found)."""

    names: tuple[str, ...]
    start: Evaluation
    best: Evaluation
    improved: bool
    message: str
    history: list[dict[str, Any]]
    runs: int
    constraints: tuple[Constraint, ...]


@dataclass
class TuneProblem:
    """A tuning problem over ``study``'s parameters (see the module doc).

    ``environment`` gives the numbers the metrics may name (a diagram file's
    parameters); ``metric_names[j]`` the name they know parameter j by.
    """

    study: Sensitivities
    duration: float
    cost: Expression
    constraints: tuple[Constraint, ...]
    lower: np.ndarray
    upper: np.ndarray
    start: np.ndarray
    environment: Mapping[str, Any] = field(default_factory=dict)
    metric_names: Sequence[str | None] = ()
    method: str = "SLSQP"
    max_iterations: int = 40
    tolerance: float = 1e-4

    def check(self) -> None:
        """DesignError for bounds that do not hold the start, or an unknown method."""
        if self.method not in METHODS:
            raise DesignError(f"the method is one of {', '.join(METHODS)}, got {self.method!r}")
        names = self.study.names
        for name, lo, hi, x in zip(names, self.lower, self.upper, self.start, strict=True):
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise DesignError(
                    f"parameter {name!r}: the bounds are two finite numbers, lower < upper; "
                    f"got [{lo:g}, {hi:g}]"
                )
            if not lo <= x <= hi:
                raise DesignError(
                    f"parameter {name!r}: its start {x:g} is outside its bounds [{lo:g}, {hi:g}]"
                )


Progress = Callable[[str], None]


def tune(problem: TuneProblem, progress: Progress | None = None) -> TuneResult:
    """Solve ``problem``; ``progress`` is told one line per iteration."""
    from scipy import optimize

    problem.check()
    span = problem.upper - problem.lower
    seen: list[Evaluation] = []
    memo: dict[bytes, Evaluation] = {}
    scales = np.array([c.scale for c in problem.constraints])

    def evaluate(z: np.ndarray) -> Evaluation:
        z = np.clip(np.asarray(z, dtype=float), 0.0, 1.0)
        key = z.tobytes()
        if key not in memo:
            memo[key] = _evaluate(problem, problem.lower + z * span)
            seen.append(memo[key])
        return memo[key]

    z0 = (problem.start - problem.lower) / span
    start = evaluate(z0)
    cost_scale = abs(start.cost) if start.cost != 0 and math.isfinite(start.cost) else 1.0
    history: list[dict[str, Any]] = [_record(problem, 0, start, scales, len(seen))]
    if progress is not None:
        progress(_line(problem, history[-1], start.cost))

    def cost(z):
        return evaluate(z).cost / cost_scale

    def cost_gradient(z):
        return evaluate(z).cost_gradient * span / cost_scale

    def constraint_values(z):  # ≥ 0 when met, as scipy's inequality constraints
        return -evaluate(z).constraints / scales

    def constraint_jacobian(z):
        return -evaluate(z).constraint_gradients * span / scales[:, None]

    stall = _Stall(problem.tolerance, scales)

    def callback(z, *_state):
        point = evaluate(z)
        history.append(_record(problem, len(history), point, scales, len(seen)))
        if progress is not None:
            progress(_line(problem, history[-1], start.cost))
        if stall.stalled(_best(seen, start, scales)):
            raise StopIteration

    bounds = optimize.Bounds(np.zeros_like(z0), np.ones_like(z0))
    stopped = ""
    if not problem.constraints:
        constraints: list = []
    elif problem.method == "SLSQP":
        constraints = [{"type": "ineq", "fun": constraint_values, "jac": constraint_jacobian}]
    else:
        constraints = [
            optimize.NonlinearConstraint(constraint_values, 0.0, np.inf, jac=constraint_jacobian)
        ]
    tolerances = (
        {"ftol": problem.tolerance}
        if problem.method == "SLSQP"
        else {"gtol": problem.tolerance, "xtol": problem.tolerance}
    )
    try:
        optimize.minimize(
            cost,
            z0,
            jac=cost_gradient,
            method=problem.method,
            bounds=bounds,
            constraints=constraints,
            callback=callback,
            options={"maxiter": problem.max_iterations, **tolerances},
        )
    except _RunFailed as failed:
        stopped = f"; the run failed at {failed.where} ({failed.reason}), the search stopped there"
    best = _best(seen, start, scales)
    improved = best is not start
    if improved:
        message = (
            f"the cost went from {start.cost:.6g} to {best.cost:.6g} in {len(history) - 1} "
            f"iterations ({len(seen)} runs){stopped}"
        )
    else:
        why = (
            "every point tried costs more or breaks a constraint"
            if len(seen) > 1
            else "the optimizer found no direction that lowers the cost"
        )
        message = (
            f"no improvement on the start point ({why}; cost {start.cost:.6g}): the start "
            f"values are kept{stopped}"
        )
    return TuneResult(
        problem.study.names,
        start,
        best,
        improved,
        message,
        history,
        len(seen),
        problem.constraints,
    )


#: Iterations in a row without a better point after which the search stops.
STALL = 3


class _Stall:
    """Whether the best point has stopped improving: for :data:`STALL` iterations, no
    feasible point better by more than ``tolerance`` (relative) than the best before."""

    def __init__(self, tolerance: float, scales: np.ndarray) -> None:
        self.tolerance = tolerance
        self.scales = scales
        self.best: Evaluation | None = None
        self.count = 0

    def stalled(self, best: Evaluation) -> bool:
        previous, self.best = self.best, best
        better = best is not previous and (
            previous is None
            or previous.violation(self.scales) > FEASIBILITY
            or previous.cost - best.cost > self.tolerance * abs(previous.cost)
        )
        if previous is None or better:
            self.count = 0
            return False
        self.count += 1
        return self.count >= STALL


class _RunFailed(Exception):
    def __init__(self, where: str, reason: str) -> None:
        super().__init__(reason)
        self.where = where
        self.reason = reason


def _evaluate(problem: TuneProblem, values: np.ndarray) -> Evaluation:
    """One run at ``values``: the cost, the constraints and their gradients."""
    try:
        run = problem.study.run(problem.duration, values)
    except SimulationError as exc:
        raise _RunFailed(_point(problem.study.names, values), str(exc)) from exc
    names = list(problem.metric_names) or None
    cost, cost_gradient = metric_gradient(problem.cost, run, problem.environment, names)
    rows = [metric_gradient(c.value, run, problem.environment, names) for c in problem.constraints]
    p = len(values)
    return Evaluation(
        values=values.copy(),
        cost=cost,
        constraints=np.array([v for v, _ in rows]),
        cost_gradient=cost_gradient,
        constraint_gradients=np.array([g for _, g in rows]).reshape(len(rows), p),
        run=run,
    )


def _best(seen: list[Evaluation], start: Evaluation, scales: np.ndarray) -> Evaluation:
    """The lowest cost among the feasible points (the least violation if none is), the start
    unless another is strictly better."""
    best = start
    for point in seen[1:]:
        if not math.isfinite(point.cost):
            continue
        v_point, v_best = point.violation(scales), best.violation(scales)
        if _better(point.cost, v_point, best.cost, v_best):
            best = point
    return best


def _better(cost: float, violation: float, best_cost: float, best_violation: float) -> bool:
    """A feasible point beats an infeasible one, then the lower cost; among infeasible
    points, the smaller violation."""
    if violation <= FEASIBILITY:
        return best_violation > FEASIBILITY or cost < best_cost
    return best_violation > FEASIBILITY and violation < best_violation


def _record(
    problem: TuneProblem, iteration: int, point: Evaluation, scales: np.ndarray, runs: int
) -> dict[str, Any]:
    return {
        "iteration": iteration,
        "cost": point.cost,
        "constraints": point.constraints.tolist(),
        "violation": point.violation(scales),
        "values": dict(zip(problem.study.names, point.values.tolist(), strict=True)),
        "runs": runs,
    }


def _point(names: Sequence[str], values: np.ndarray) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, values, strict=True))


def _line(problem: TuneProblem, record: dict[str, Any], start_cost: float) -> str:
    """``iteration 3: cost 0.00812 (start 0.00882); max(abs(arm.F[0])) <= 8 (met, slack 0.8);
    Kp = 31.2, ... (5 runs)``."""
    parts = [f"iteration {record['iteration']}: cost {record['cost']:.6g}"]
    if record["iteration"]:
        parts[0] += f" (start {start_cost:.6g})"
    for c, value in zip(problem.constraints, record["constraints"], strict=True):
        state = (
            f"met, slack {-value:.4g}" if value <= FEASIBILITY * c.scale else f"over by {value:.4g}"
        )
        parts.append(f"{c.text} ({state})")
    values = _point(problem.study.names, np.array(list(record["values"].values())))
    return f"{'; '.join(parts)}; {values} ({record['runs']} runs)"
