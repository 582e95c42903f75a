"""Product and quotient: y = u1 × u2 ÷ u3 ..., component-wise."""

from __future__ import annotations

from blocks.engine.block import Block
from blocks.engine.ops import any_true
from blocks.errors import ParameterError
from blocks.library.registry import register


@register("product")
class Product(Block):
    """An element-wise product and quotient of equally wide inputs, y = u1^s1 · u2^s2 · ...

    with s_i = +1 for ``*`` and −1 for ``/``, computed left to right with multiplications
    and divisions only (a leading ``/`` starts from 1/u1). A divisor component that is 0
    stops the run with a ZeroDivisionError naming the input (in every engine).

    Parameters
    ----------
    ops
        One ``*`` or ``/`` per input, in order; the inputs are named u1, u2, ...
        (``"**/"`` gives y = u1·u2/u3).
    width
        Width of every input and of the output.

    Example: a power from a voltage and a current is ``Product("**")`` with the voltage on
    u1 and the current on u2; a normalized error e/|r| is ``Product("*/")``.
    """

    def __init__(self, ops: str = "**", width: int = 1) -> None:
        if not isinstance(ops, str) or not ops or any(c not in "*/" for c in ops):
            raise ParameterError(f"product: ops must be a string of * and /, got {ops!r}")
        if not isinstance(width, int) or isinstance(width, bool) or width < 1:
            raise ParameterError(f"product: width must be a positive integer, got {width!r}")
        self.ops = ops
        self.width = width
        super().__init__(inputs={f"u{i + 1}": width for i in range(len(ops))}, outputs={"y": width})

    def output(self, t, state, inputs):
        for i, (op, u) in enumerate(zip(self.ops, inputs, strict=True)):
            if op == "/":
                for j, x in enumerate(u):
                    if any_true(x == 0.0):
                        raise ZeroDivisionError(
                            f"product: input u{i + 1}[{j}] is 0 and divides (ops {self.ops!r})"
                        )
        return (tuple(self._component(inputs, j) for j in range(self.width)),)

    def _component(self, inputs, j):
        """u1[j] ·/÷ u2[j] ·/÷ ..., left to right."""
        (op, first), *rest = zip(self.ops, inputs, strict=True)
        total = first[j] if op == "*" else 1.0 / first[j]
        for op, u in rest:
            total = total * u[j] if op == "*" else total / u[j]
        return total
