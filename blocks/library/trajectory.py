"""A desired trajectory from expressions of time: xd, ẋd and ẍd, differentiated exactly."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from blocks.engine.block import Block, Port
from blocks.errors import ParameterError
from blocks.expressions import ExpressionError, parse_expression
from blocks.library.expression_values import expression_value
from blocks.library.registry import register

#: The default scenario's xd(t) (model.md), m.
SCENARIO_XD = ("0.5 + 0.15*(1 - cos(pi*t/10))", "0.1*sin(pi*t/5)")


@register("trajectory")
class Trajectory(Block):
    """xd(t) from one expression of t per axis, with ẋd and ẍd as their symbolic derivatives.

    Outputs ``xd`` (m), ``xd_dot`` (m/s) and ``xd_ddot`` (m/s²), each of width
    ``len(xd)``. The derivatives are taken from the expressions themselves
    (:meth:`blocks.expressions.Expression.derivative`), so they are exact, not
    finite differences. An expression may use t (s), the functions and constants
    of :mod:`blocks.expressions` and the names in ``constants``.

    Parameters
    ----------
    xd
        One expression string per axis, e.g. ``["0.5 + 0.15*(1 - cos(pi*t/10))",
        "0.1*sin(pi*t/5)"]`` (m); the default is the scenario of Figure 1.
    constants
        Named numbers the expressions may use, e.g. ``{"amplitude": 0.15}``.
    dt
        Sample period, s; None runs at every base tick.
    """

    def __init__(
        self,
        xd: Sequence[str] = SCENARIO_XD,
        constants: Mapping[str, float] | None = None,
        dt: float | None = None,
    ) -> None:
        if isinstance(xd, str) or not xd:
            raise ParameterError(
                "trajectory: xd must be a list of expression strings, one per axis"
            )
        self.xd = list(xd)
        self.constants = dict(constants) if constants else None
        self.dt = dt
        consts = {k: float(v) for k, v in (self.constants or {}).items()}
        self._env = consts
        self._trees = []
        self._closures = []
        for axis, text in enumerate(self.xd):
            try:
                position = parse_expression(str(text))
                unknown = position.names - {"t"} - set(consts)
                if unknown:
                    raise ParameterError(
                        f"trajectory: xd[{axis}] = {text!r} uses {', '.join(sorted(unknown))}, "
                        "which is neither t nor one of the constants"
                    )
                velocity = position.derivative("t")
                acceleration = velocity.derivative("t")
                exprs = (position, velocity, acceleration)
                # Compiling also refuses constant parts that cannot be evaluated.
                self._closures.append(tuple(e.compile(["t"], consts) for e in exprs))
                self._trees.append(tuple(e.tree for e in exprs))
            except ExpressionError as exc:
                raise ParameterError(f"trajectory: xd[{axis}] = {text!r}: {exc}") from exc
        n = len(self.xd)
        super().__init__(
            outputs=[
                Port("xd", n, "m", "desired position"),
                Port("xd_dot", n, "m/s", "desired velocity"),
                Port("xd_ddot", n, "m/s²", "desired acceleration"),
            ],
            feedthrough=False,
            sample_time=dt,
        )

    def output(self, t, state, inputs):
        if isinstance(t, float):  # the interpreted loop: the trees compiled to closures
            fns = self._closures
            return tuple(tuple(f[i](t) for f in fns) for i in range(3))
        env = {**self._env, "t": t}  # traced (or any other kind of) time: the trees themselves
        return tuple(tuple(expression_value(f[i], env) for f in self._trees) for i in range(3))
