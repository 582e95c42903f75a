"""Sum with signs: y = ±u1 ± u2 ± ..."""

from __future__ import annotations

from blocks.engine.block import Block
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
        return (tuple(self._component(inputs, i) for i in range(self.width)),)

    def _component(self, inputs, i):
        """±u1[i] ± u2[i] ± ..., left to right: additions and subtractions only."""
        first, *rest = zip(self.signs, inputs, strict=True)
        total = first[1][i] if first[0] == "+" else -first[1][i]
        for sign, u in rest:
            total = total + u[i] if sign == "+" else total - u[i]
        return total
