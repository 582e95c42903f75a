"""Tuning against problems whose optimum is known, and what it says when it cannot improve."""

from __future__ import annotations

import numpy as np
import pytest

from blocks import Diagram
from blocks.design import DesignError, Sensitivities
from blocks.design.tune import TuneProblem, parse_constraint, tune
from blocks.expressions import ExpressionError
from blocks.library import Constant, Gain, Sum, UnitDelay
from blocks.sweep.metrics import parse_metric


def constant_pair() -> Diagram:
    d = Diagram()
    d.add("c", Constant([0.0, 0.0]))
    d.add("g", Gain(1.0, width=2))
    d.connect("c.y", "g.u")
    d.record("g.y")
    return d


def problem(study, cost, constraints=(), start=(0.0, 0.0), lower=-10.0, upper=10.0, **kw):
    n = len(study.parameters)
    return TuneProblem(
        study=study,
        duration=0.5,
        cost=parse_metric(cost),
        constraints=tuple(parse_constraint(c) for c in constraints),
        lower=np.full(n, lower),
        upper=np.full(n, upper),
        start=np.asarray(start, dtype=float),
        **kw,
    )


QUADRATIC = "mean((g.y[0] - 3)**2) + mean((g.y[1] + 1)**2)"


@pytest.mark.parametrize("method", ["SLSQP", "trust-constr"])
def test_an_unconstrained_quadratic_finds_its_minimum(method):
    study = Sensitivities(
        constant_pair(), ["c.value[0]", "c.value[1]"], base_step=0.1, engine="python"
    )
    lines = []
    result = tune(problem(study, QUADRATIC, method=method), progress=lines.append)
    assert result.improved
    np.testing.assert_allclose(result.best.values, [3.0, -1.0], atol=1e-4)
    assert result.best.cost < 1e-7
    assert lines[0].startswith("iteration 0: cost 10")
    assert len(lines) == len(result.history) >= 2
    assert "c.value[0] = " in lines[-1] and "runs)" in lines[-1]


def test_a_constraint_moves_the_optimum_to_its_projection():
    """min (a−3)² + (b+1)² with a + b <= 1: the projection of (3, −1), (2.5, −1.5)."""
    study = Sensitivities(
        constant_pair(), ["c.value[0]", "c.value[1]"], base_step=0.1, engine="python"
    )
    result = tune(problem(study, QUADRATIC, ["final(g.y[0]) + final(g.y[1]) <= 1"]))
    np.testing.assert_allclose(result.best.values, [2.5, -1.5], atol=1e-5)
    assert result.best.cost == pytest.approx(0.5, abs=1e-5)
    assert result.best.constraints[0] <= 1e-6


def test_a_bound_holds_the_optimum_at_it():
    study = Sensitivities(
        constant_pair(), ["c.value[0]", "c.value[1]"], base_step=0.1, engine="python"
    )
    p = problem(study, QUADRATIC, lower=-0.5, upper=2.0)
    result = tune(p)
    np.testing.assert_allclose(result.best.values, [2.0, -0.5], atol=1e-6)


def deadbeat(a: float) -> Diagram:
    """x[k+1] = x[k] + a·(1 − x[k]): the error to a unit step decays as (1 − a)^k."""
    d = Diagram()
    d.add("r", Constant(1.0))
    d.add("e", Sum("+-"))
    d.add("k", Gain(a))
    d.add("s", Sum("++"))
    d.add("x", UnitDelay(dt=0.1))
    d.connect("r.y", "e.u1")
    d.connect("x.y", "e.u2")
    d.connect("e.y", "k.u")
    d.connect("k.y", "s.u1")
    d.connect("x.y", "s.u2")
    d.connect("s.y", "x.u")
    d.record("e.y")
    return d


def test_a_dynamic_loop_is_tuned_to_deadbeat():
    """The sum of squared errors Σ (1 − a)^2k is smallest at a = 1 (deadbeat)."""
    study = Sensitivities(deadbeat(0.3), ["k.K"], engine="python")
    p = problem(study, "ise(e.y)", start=[0.3], lower=0.05, upper=1.9, tolerance=1e-10)
    p.duration = 2.0
    result = tune(p)
    assert result.improved
    assert result.best.values[0] == pytest.approx(1.0, abs=1e-3)


def test_a_start_at_the_optimum_is_kept_and_said_so():
    study = Sensitivities(
        constant_pair(), ["c.value[0]", "c.value[1]"], base_step=0.1, engine="python"
    )
    result = tune(problem(study, QUADRATIC, start=[3.0, -1.0]))
    assert not result.improved
    assert result.best is result.start
    np.testing.assert_array_equal(result.best.values, [3.0, -1.0])
    assert result.message.startswith("no improvement on the start point")
    assert "the start values are kept" in result.message


def test_a_cost_the_parameters_do_not_move_cannot_improve():
    study = Sensitivities(constant_pair(), ["g.K"], base_step=0.1, engine="python")
    result = tune(problem(study, "mean(g.y[0] * 0 + 1)", start=[1.0]))
    assert not result.improved
    assert "no improvement" in result.message


def test_mistakes_in_the_problem():
    study = Sensitivities(constant_pair(), ["c.value[0]"], base_step=0.1, engine="python")
    with pytest.raises(DesignError, match=r"its start 20 is outside its bounds \[-10, 10\]"):
        tune(problem(study, QUADRATIC, start=[20.0]))
    with pytest.raises(DesignError, match="the method is one of"):
        tune(problem(study, QUADRATIC, start=[0.0], method="nelder"))
    with pytest.raises(ExpressionError, match="one comparison"):
        parse_constraint("max(g.y[0])")
    with pytest.raises(ExpressionError, match="one comparison"):
        parse_constraint("max(g.y[0]) == 2")
    ge = parse_constraint("min(g.y[0]) >= 2")
    assert ge.sense == ">=" and ge.scale == 2.0
