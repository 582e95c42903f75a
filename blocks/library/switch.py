"""Switch: y = u1 where the control passes the threshold, else u3 (Simulink's Switch)."""

from __future__ import annotations

from typing import Any

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.members import coefficient, count_members
from blocks.errors import ParameterError
from blocks.library.integrator import check_width
from blocks.library.registry import register

CRITERIA = (">=", ">")


@register("switch")
class Switch(Block):
    """Passes u1 or u3 on: y = u1 if control ≥ threshold, else y = u3 (every component).

    Simulink's Switch, with its port order: u1 (passed when the criterion holds), the
    control, u3 (passed otherwise). ``criterion: ">"`` passes u1 only where
    control > threshold. A NaN control fails either criterion and passes u3. Both data
    inputs are computed every tick (the switch selects, it does not skip a branch).

    Parameters
    ----------
    threshold
        Threshold of the control, in its units (may be ``Members``).
    criterion
        ``">="`` (default) or ``">"``: when u1 is passed.
    width
        Width of u1, u3 and y; the control has width 1.

    Example: ``Switch(threshold=0.5)`` with u1 = 10, u3 = −10 gives 10 for a control of
    0.5 or more and −10 below.
    """

    tunable_parameters = frozenset({"threshold"})

    def __init__(self, threshold: Any = 0.0, criterion: str = ">=", width: int = 1) -> None:
        self.threshold = threshold
        self.criterion = criterion
        self.width = width
        name = "switch"
        n = check_width(name, width)
        if criterion not in CRITERIA:
            raise ParameterError(f"{name}: criterion must be >= or >, got {criterion!r}")
        try:
            self._threshold = coefficient(threshold)
        except (TypeError, ValueError):
            raise ParameterError(f"{name}: threshold must be a number, got {threshold!r}") from None
        super().__init__(inputs={"u1": n, "control": 1, "u3": n}, outputs={"y": n})

    @property
    def members(self) -> int | None:
        return count_members(self.threshold)

    def output(self, t, state, inputs):
        u1, (control,), u3 = inputs
        th = self._threshold
        passes = control >= th if self.criterion == ">=" else control > th
        return (tuple(ops.where(passes, a, b) for a, b in zip(u1, u3, strict=True)),)
