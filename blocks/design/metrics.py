"""A metric of a run and its gradient with respect to the run's parameters.

A metric (:mod:`blocks.sweep.metrics`: ``rms(xi.y[0])``, ``max(abs(arm.F[0]))``,
an ISE, a settling time) is a function m(y) of the recorded signals y, and the
run gives y and its exact derivatives s_j = ∂y/∂p_j
(:mod:`blocks.design.sensitivity`), so

    ∂m/∂p_j = m'(y)·s_j,

the derivative of the metric along the signals' sensitivity. It is taken from
the metric's own evaluation, vectorized over members: member 0 is y, members
2j+1 and 2j+2 are y ± δ_j s_j (δ_j = :data:`RELATIVE_STEP`·|p_j|, p_j ± δ_j where
the metric names the parameter itself), and the central difference of the
metric over them is its directional derivative, with no run of the diagram
again. For the metrics smooth in y (mean, rms, integral, ISE, a final value)
this is the derivative to the rounding of m over the step (about
1e-16·|m|/(δ_j·|∂m/∂p_j|) relative, 1e-8 for Figure 1's smallest); for a max or
min it is the derivative at the row of the extremum (the subgradient, exact but
for ties and that rounding);
a metric measured in whole rows (rise and settling time, ``first_time``, a
peak's time) is piecewise constant in y, and its derivative is 0 almost
everywhere, as it is for the run: an optimizer needs a smooth cost.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from blocks.design.sensitivity import SensitivityResults
from blocks.expressions import Expression
from blocks.sweep.metrics import evaluate_metric, parse_metric, signal_names

#: The step of the directional difference, relative to each parameter's value.
RELATIVE_STEP = 1e-6


def metric_gradient(
    metric: str | Expression,
    run: SensitivityResults,
    parameters: Mapping[str, Any] | None = None,
    names: Sequence[str | None] | None = None,
) -> tuple[float, np.ndarray]:
    """The value of ``metric`` on ``run`` and its gradient (one entry per parameter of the run).

    ``parameters`` are the numbers the metric may name (a diagram file's
    parameters); ``names[j]``, when given, is the name the metric knows parameter j
    by (its value then moves with p_j).
    """
    expression = metric if isinstance(metric, Expression) else parse_metric(metric)
    p = len(run.parameters)
    members = 1 + 2 * p
    steps = np.array([RELATIVE_STEP * (abs(v) if v != 0.0 else 1.0) for v in run.values])
    sign = np.zeros(members)
    sign[1::2], sign[2::2] = 1.0, -1.0
    which = np.repeat(np.arange(p), 2)  # the parameter of members 1, 2, 3, ...
    offsets = np.zeros((members, p))
    offsets[1 + np.arange(2 * p), which] = sign[1:] * steps[which]
    signals = {}
    for name in signal_names(expression):
        if name not in run.derivatives:
            continue  # evaluate_metric names it as not recorded
        y, s = run[name], run.derivatives[name]  # (rows, width), (rows, width, p)
        signals[name] = y[None] + np.einsum("mj,rwj->mrw", offsets, s)
    env = dict(parameters or {})
    for j, name in enumerate(names or ()):
        if name is not None and name in expression.names:
            env[name] = run.values[j] + offsets[:, j]
    values = evaluate_metric(expression, signals, run.t, env, members)
    gradient = (values[1::2] - values[2::2]) / (2.0 * steps)
    return float(values[0]), gradient
