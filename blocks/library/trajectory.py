"""A desired trajectory from expressions of time: xd, ẋd and ẍd, differentiated exactly."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from blocks.engine.backend import Backend
from blocks.engine.block import Block, Port
from blocks.engine.emit import EmitContext, Emitted
from blocks.errors import ParameterError
from blocks.expressions import ExpressionError, parse_expression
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
        self._functions = []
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
                self._functions.append(
                    tuple(e.compile(["t"], consts) for e in (position, velocity, acceleration))
                )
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
        fns = self._functions
        return tuple(tuple(f[i](t) for f in fns) for i in range(3))

    def kernels(self, backend: Backend):
        if len(self._functions) != 2:
            return self.output, self.update
        (x1, v1, a1), (x2, v2, a2) = self._functions

        def output(t, state, inputs):
            return ((x1(t), x2(t)), (v1(t), v2(t)), (a1(t), a2(t)))

        return output, self.update

    def emit(self, ctx: EmitContext) -> Emitted:
        """The fused path's source: each compiled expression called with t."""
        lines = []
        for i, port in enumerate(("xd", "xd_dot", "xd_ddot")):
            for axis, name in enumerate(ctx.outputs[port]):
                fn = ctx.bind(self._functions[axis][i], port)
                lines.append(f"{name} = {fn}(t)")
        return Emitted(output=lines)
