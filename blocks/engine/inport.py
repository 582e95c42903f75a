"""An input of a diagram set from outside the run: the open input port of a sub-diagram.

A sub-diagram that is exported (as an FMU) or driven by another program has
inputs that no block of its own computes. :class:`Inport` stands for such an
input: a source whose value the caller sets between ticks (Simulink's Inport,
the input port of a Drake Diagram). In a traced program its components are
held values, never computed, so generated code reads them from wherever the
caller wrote them.
"""

from __future__ import annotations

from collections.abc import Sequence

from blocks.engine.block import Block, Port
from blocks.errors import ParameterError


class Inport(Block):
    """A width-``width`` signal set from outside; ``value`` is what it holds until then.

    Parameters
    ----------
    width
        The number of components.
    value
        The value before the caller sets one (units of the signal it stands for).
    unit, description
        Of the signal it stands for (an exported FMU's input variable carries them).
    """

    type_name = "inport"

    #: Its value is not computed in the run: traced programs read it as a held value.
    external = True

    def __init__(
        self,
        width: int = 1,
        value: Sequence[float] | float = 0.0,
        unit: str = "",
        description: str = "",
    ) -> None:
        if isinstance(width, bool) or not isinstance(width, int) or width < 1:
            raise ParameterError(f"inport: width must be a whole number >= 1, got {width!r}")
        values = tuple(float(v) for v in value) if isinstance(value, Sequence) else None
        if values is None:
            values = (float(value),) * width
        if len(values) != width:
            raise ParameterError(f"inport: {len(values)} values for width {width}")
        self.width = width
        self.value = values
        self.unit = unit
        self.description = description
        super().__init__(
            outputs=[Port("y", width, unit, description)], feedthrough=False, sample_time=None
        )

    def initial_output(self) -> tuple:
        return (self.value,)

    def output(self, t: float, state: tuple, inputs: Sequence) -> tuple:
        return (self.value,)
