"""A source computed by a function of time."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from blocks.engine.block import Block
from blocks.errors import ParameterError
from blocks.library.registry import register


@register("time_function")
class TimeFunction(Block):
    """y = function(t): any Python callable of time (s) that returns ``width`` numbers.

    Parameters
    ----------
    function
        A callable ``f(t) -> sequence of width floats`` (or a float when width is 1).
        This runs user code; diagram files reach it only through an explicit
        ``module:function`` reference or a safe expression.
    width
        Port width.
    unit
        Unit of the signal.
    """

    traceable = False  # runs the user's Python as it is

    def __init__(
        self, function: Callable[[float], Sequence[float] | float], width: int = 1, unit: str = ""
    ) -> None:
        if not callable(function):
            raise ParameterError(f"time_function: {function!r} is not callable")
        self.function = function
        self.width = width
        self.unit = unit
        super().__init__(outputs={"y": width}, feedthrough=False)

    def output(self, t, state, inputs):
        value = self.function(t)
        if self.width == 1 and not isinstance(value, (tuple, list)):
            return ((value,),)
        return (tuple(value),)
