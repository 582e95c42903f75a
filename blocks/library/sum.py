"""Sum with signs: y = ±u1 ± u2 ± ..."""

from __future__ import annotations

from blocks.engine.backend import Backend
from blocks.engine.block import Block
from blocks.engine.emit import EmitContext, Emitted, assign, linear_combination
from blocks.errors import ParameterError
from blocks.library.registry import register


@register("sum")
class Sum(Block):
    """A signed sum of equally wide inputs, y = s1·u1 + s2·u2 + ... with s_i = ±1.

    Parameters
    ----------
    signs
        One ``+`` or ``-`` per input, in order; the inputs are named u1, u2, ...
        (``"+-"`` gives y = u1 − u2).
    width
        Width of every input and of the output.

    Example: e0 = x − x0 is ``Sum("+-", width=2)`` with x on u1 and x0 on u2.
    """

    def __init__(self, signs: str = "++", width: int = 1) -> None:
        if not signs or any(c not in "+-" for c in signs):
            raise ParameterError(f"sum: signs must be a string of + and -, got {signs!r}")
        self.signs = signs
        self.width = width
        super().__init__(
            inputs={f"u{i + 1}": width for i in range(len(signs))}, outputs={"y": width}
        )

    def output(self, t, state, inputs):
        coefs = [1.0 if c == "+" else -1.0 for c in self.signs]
        return (
            tuple(
                sum(c * u[i] for c, u in zip(coefs, inputs, strict=True)) for i in range(self.width)
            ),
        )

    def kernels(self, backend: Backend):
        if self.signs == "++":

            def add(t, state, inputs):
                a, b = inputs
                return (tuple([x + y for x, y in zip(a, b)]),)  # noqa: B905 - widths are checked

            return add, self.update
        if self.signs == "+-":

            def subtract(t, state, inputs):
                a, b = inputs
                return (tuple([x - y for x, y in zip(a, b)]),)  # noqa: B905 - widths are checked

            return subtract, self.update
        return self.output, self.update

    def emit(self, ctx: EmitContext) -> Emitted:
        """y[i] = ±u1[i] ± u2[i] ..., inlined for the fused path."""
        ports = list(ctx.inputs.values())
        coefs = [1.0 if c == "+" else -1.0 for c in self.signs]
        rows = [
            [(c, port[i]) for c, port in zip(coefs, ports, strict=True)] for i in range(self.width)
        ]
        return Emitted(output=assign(ctx.outputs["y"], [linear_combination(r) for r in rows]))
