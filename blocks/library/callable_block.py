"""Python callables as blocks: the protocol for stateful callables, and plain functions.

These are the one place where a diagram runs user code; a diagram file reaches
them only through an explicit ``module:function`` reference.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from blocks.engine.block import Block
from blocks.errors import ParameterError
from blocks.library.registry import register


@register("function")
class FunctionBlock(Block):
    """A stateless block computed by a plain function, ``y = function(t, u1, u2, ...)``.

    The function receives the time (s) and one sequence per input port, in
    order, and returns the value of the single output port (a sequence of
    ``width`` numbers, or a number when the width is 1), or a tuple with one
    value per output port when there are several.

    Parameters
    ----------
    function
        The callable.
    inputs
        Input port names and widths, in the order the function takes them.
    outputs
        Output port names and widths.
    feedthrough
        Whether the outputs depend directly on the inputs (default True); give
        False for a function of time alone.
    dt
        Sample period, s; None runs at every base step.
    """

    traceable = False  # runs the user's Python as it is

    def __init__(
        self,
        function: Callable[..., Any],
        inputs: Mapping[str, int] | None = None,
        outputs: Mapping[str, int] | None = None,
        feedthrough: bool = True,
        dt: float | None = None,
    ) -> None:
        if not callable(function):
            raise ParameterError(f"function: {function!r} is not callable")
        self.function = function
        self.inputs = dict(inputs or {})
        self.outputs = dict(outputs or {"y": 1})
        self.feedthrough = feedthrough
        self.dt = dt
        super().__init__(
            inputs=self.inputs, outputs=self.outputs, feedthrough=feedthrough, sample_time=dt
        )
        self._single = len(self.output_ports) == 1
        self._scalar = self._single and self.output_ports[0].width == 1
        self._widths = tuple(p.width for p in self.output_ports)

    def output(self, t, state, inputs):
        value = self.function(t, *inputs)
        if self._single:
            if (
                self._scalar
                and not isinstance(value, (tuple, list))
                and not hasattr(value, "__len__")
            ):
                return ((value,),)
            ports = (tuple(value),)
        else:
            ports = tuple(tuple(v) for v in value)
        if tuple(map(len, ports)) != self._widths:
            raise ValueError(self._shape_mismatch(ports))
        return ports

    def _shape_mismatch(self, ports: tuple) -> str:
        """What the function returned against what its output ports declare."""
        fn = self.function
        name = f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
        if len(ports) != len(self._widths):
            declared = ", ".join(f"{p.name} ({p.width})" for p in self.output_ports)
            return f"function {name} returned {len(ports)} port values; its outputs are {declared}"
        wrong = [
            f"{len(v)} values for output {p.name} of width {p.width}"
            for v, p in zip(ports, self.output_ports, strict=True)
            if len(v) != p.width
        ]
        return f"function {name} returned {', '.join(wrong)}"


@register("discrete_callable")
class DiscreteCallable(Block):
    """A stateful block given by three callables, the block protocol without a subclass.

    Parameters
    ----------
    output
        ``output(t, state, inputs) -> tuple of output port values``.
    update
        ``update(t, state, inputs) -> new state`` (a tuple of numbers).
    initial_state
        The state at t = 0, a sequence of numbers.
    inputs
        Input port names and widths.
    outputs
        Output port names and widths.
    feedthrough
        ``True`` (every output depends on every input), ``False``, or a mapping
        ``output -> list of inputs``.
    dt
        Sample period, s; None runs at every base step.
    """

    traceable = False  # runs the user's Python as it is

    def __init__(
        self,
        output: Callable[..., Any],
        update: Callable[..., Any],
        initial_state: Sequence[float] = (),
        inputs: Mapping[str, int] | None = None,
        outputs: Mapping[str, int] | None = None,
        feedthrough: bool | Mapping[str, Iterable[str]] = True,
        dt: float | None = None,
    ) -> None:
        for name, fn in (("output", output), ("update", update)):
            if not callable(fn):
                raise ParameterError(f"discrete_callable: {name} {fn!r} is not callable")
        self._output_fn = output
        self._update_fn = update
        self.inputs = dict(inputs or {})
        self.outputs = dict(outputs or {})
        self.feedthrough = feedthrough
        self.dt = dt
        self._x0 = tuple(float(x) for x in initial_state)
        super().__init__(
            inputs=self.inputs, outputs=self.outputs, feedthrough=feedthrough, sample_time=dt
        )
        self._widths = tuple(p.width for p in self.output_ports)

    def parameters(self) -> dict[str, Any]:
        return {
            "output": self._output_fn,
            "update": self._update_fn,
            "initial_state": list(self._x0),
            "inputs": self.inputs,
            "outputs": self.outputs,
            "feedthrough": self.feedthrough,
            "dt": self.dt,
        }

    def initial_state(self) -> tuple:
        return self._x0

    def output(self, t, state, inputs):
        ports = self._output_fn(t, state, inputs)
        try:
            fits = len(ports) == len(self._widths) and all(
                len(v) == w for v, w in zip(ports, self._widths, strict=True)
            )
        except TypeError:  # a number where a port's tuple belongs
            fits = False
        if not fits:
            fn = self._output_fn
            name = f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
            declared = ", ".join(f"{p.name} ({p.width})" for p in self.output_ports) or "none"
            raise ValueError(
                f"output function {name} returned {ports!r}; it must return one tuple per "
                f"output port, of the port's width: {declared}"
            )
        return ports

    def update(self, t, state, inputs):
        return tuple(self._update_fn(t, state, inputs))
