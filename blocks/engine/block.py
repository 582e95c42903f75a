"""The block model: declared ports, a discrete state, a sample time, direct feedthrough.

A :class:`Block` describes; it holds no run values. Its life in a run is

``initial_state()``
    the state at t = 0, a tuple of components;
``output(t, state, inputs)``
    the values of its output ports at a hit, a tuple with one entry per output
    port, each a tuple of ``width`` components;
``update(t, state, inputs)``
    the state at the block's next hit, from the state and inputs at this hit.

A *continuous* block (``continuous_states > 0``, or zero crossings) runs at every
tick, and between ticks the solver integrates the first ``continuous_states``
components of its state with

``derivatives(t, state, inputs)``
    their time derivatives (units of the state per second);
``zero_crossings(t, state, inputs)``
    surfaces whose sign changes are events, located in time by the solver;
``on_crossing(t, state, inputs, crossed)``
    the state just after an event (a reset, a mode change): ``crossed[i]`` is
    +1.0 where surface i rose through zero, -1.0 where it fell, 0.0 elsewhere.

The components after the continuous ones are discrete (modes): they change only
in ``update`` (at ticks) and ``on_crossing`` (at events), so the right-hand side
is smooth between events and the solver never steps across a switch.

A source whose outputs jump at times known in advance (a step, a pulse's edges)
declares them (``has_time_events``, ``next_time_event(t)``): the solver ends a
step exactly at each, and the continuous blocks it feeds see it constant in between.

``inputs`` is a sequence with one entry per input port, in declaration order,
each a sequence of ``width`` components. A component is a Python float in a
single run, or a 1-D numpy array with one entry per member in a members run
(see :mod:`blocks.engine.backend`); blocks written with plain arithmetic and the
backend's math functions work in both.

``output`` and ``update`` are a block's one definition: written with plain
arithmetic and the functions of :mod:`blocks.engine.ops`, they run on floats,
on members arrays and on traced values, from which the engine generates Python
and numba-compiled code (:mod:`blocks.engine.trace`). A block that calls other
Python code (a user function, an FMU) sets ``traceable = False`` and is called
as it is.

The units of time are seconds throughout; ``t`` is the time of the hit.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from blocks.errors import DiagramError, ParameterError, SampleTimeError, UnknownParameterError
from blocks.suggestions import similar

Component = Any  # a float, or a numpy array with one entry per member
PortValue = Sequence[Component]
State = tuple
OutputFn = Callable[[float, State, Sequence[PortValue]], tuple]
UpdateFn = Callable[[float, State, Sequence[PortValue]], State]


@dataclass(frozen=True)
class Port:
    """A named port of fixed width; ``unit`` and ``description`` feed docs and FMU export."""

    name: str
    width: int
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise DiagramError(f"port name {self.name!r} is not an identifier", port=self.name)
        if not isinstance(self.width, int) or isinstance(self.width, bool) or self.width < 1:
            raise DiagramError(
                f"port {self.name!r} has width {self.width!r}; a width is a positive integer",
                port=self.name,
            )


@dataclass(frozen=True)
class SampleTime:
    """A periodic sample time: hits at ``offset + j * period`` (s), j = 0, 1, ...

    Both must be whole multiples of the run's base step; this is checked when a
    diagram is compiled, where the base step is known.
    """

    period: float
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period) and math.isfinite(self.offset)):
            raise SampleTimeError(
                f"a sample time must be finite, got period {self.period!r} and offset "
                f"{self.offset!r}"
            )
        if not (self.period > 0):
            raise SampleTimeError(f"sample period must be positive, got {self.period!r}")
        if not (0 <= self.offset < self.period):
            raise SampleTimeError(
                f"sample offset must lie in [0, period), got offset {self.offset!r} "
                f"for period {self.period!r}"
            )

    def in_ticks(self, base_step: float) -> tuple[int, int]:
        """Period and offset as whole numbers of base steps; raises if they are not whole."""
        return (
            whole_multiple(self.period, base_step, "sample period"),
            whole_multiple(self.offset, base_step, "sample offset", allow_zero=True),
        )


def whole_multiple(value: float, base_step: float, what: str, *, allow_zero: bool = False) -> int:
    """``value / base_step`` as an int, if it is whole to 1e-9 relative; else SampleTimeError."""
    ratio = value / base_step
    n = round(ratio)
    if abs(ratio - n) > 1e-9 * max(1.0, abs(ratio)) or n < (0 if allow_zero else 1):
        raise SampleTimeError(
            f"{what} {value!r} s is not a whole multiple of the base step {base_step!r} s"
        )
    return int(n)


#: The finest sample time (s) the engine resolves: periods are read as decimal fractions
#: with denominators up to 1e12.
FINEST_STEP = 1e-12


def base_step_of(periods: Sequence[float]) -> float | None:
    """The largest step that divides every period (s), or None for no periods.

    Periods are read as decimal fractions (``0.001`` is 1/1000 exactly), so
    that 0.001 and 0.0025 give 0.0005 and not a binary-rounding artefact.
    """
    fractions = [Fraction(str(p)).limit_denominator(10**12) for p in periods]
    if not fractions:
        return None
    for p, f in zip(periods, fractions, strict=True):
        if f <= 0:
            raise SampleTimeError(f"the sample time {p!r} s is finer than {FINEST_STEP} s")
    num = 0
    den = 1
    for f in fractions:
        den = den * f.denominator // _gcd(den, f.denominator)
    for f in fractions:
        num = _gcd(num, f.numerator * (den // f.denominator))
    return float(Fraction(num, den))


def _gcd(a: int, b: int) -> int:
    while b:
        a, b = b, a % b
    return abs(a)


class Block:
    """Base of every block: declared ports, state, sample time and feedthrough.

    Parameters
    ----------
    inputs, outputs
        Port declarations in order: a mapping ``name -> width`` or a sequence of
        :class:`Port`.
    feedthrough
        Which inputs each output depends on directly: a mapping
        ``output name -> iterable of input names``. ``True`` (the conservative
        default) means every output depends on every input; ``False`` means
        none does (outputs depend on the state alone).
    sample_time
        A :class:`SampleTime`, a period in seconds, or ``None`` for a block that
        runs at every tick of the base step (stateless blocks, sources, and
        continuous blocks).
    continuous_states
        How many leading components of the state are continuous (integrated by
        the solver between ticks from :meth:`derivatives`); 0 for a discrete block.
    zero_crossings
        How many zero-crossing surfaces :meth:`zero_crossings` returns.

    Subclasses store each constructor argument under an attribute of the same
    name, so that :meth:`parameters` can rebuild the block (diagram files,
    ``blocks list`` and the docs read the constructor signature).
    """

    #: Short type name under which the block library registers the class.
    type_name: str = ""

    #: Whether calling ``output``/``update`` again with the same state and inputs gives the
    #: same result and changes nothing outside the run state. False for blocks with outside
    #: state (an FMU, a user function with side effects): the engine never calls such a
    #: block twice for one tick, not even to explain a failure.
    rewindable: bool = True

    #: Whether ``output``/``update`` may be run on traced values to generate code. False for
    #: blocks that run code the engine cannot see into (user functions, FMUs).
    traceable: bool = True

    #: Whether the block's math takes its state as one vector (``ops.array(state)``: a delay
    #: line, a window of samples). While a tick is traced, a long state (more than
    #: ``ops.SMALL`` components) is then one array of the program, read and written whole
    #: (a loop in the generated code), instead of one value per component; the block's
    #: ``update`` returns the new state as an Array or a sequence. Discrete states only: a
    #: continuous block's state is always traced component by component.
    array_state: bool = False

    #: What the block's fault condition (``ops.any_true``) means, for messages of generated
    #: code that cannot run the block again to raise its own error (an exported FMU).
    fault_description: str = ""

    #: Parameters that may change between ticks without rebuilding the block (an exported
    #: FMU makes them ``tunable``; the others are fixed at initialization).
    tunable_parameters: frozenset[str] = frozenset()

    #: Parameters naming a file that a diagram file may take only from its own folder (a
    #: table of samples): front ends refuse an absolute path, or one that leads out of the
    #: folder (through ``..`` or a symlink). A program passes the block any path it likes.
    folder_files: frozenset[str] = frozenset()

    def __new__(cls, *args: Any, **kwargs: Any) -> Block:
        """Refuse a keyword the constructor does not take, naming its parameters.

        Checked here, before ``__init__`` runs, for every block class at once: the
        message is the one a diagram file gets (:func:`unknown_parameter`).
        """
        keywords = constructor_keywords(cls)
        if keywords is not None:
            for given in kwargs:
                if given not in keywords:
                    raise unknown_parameter(cls, given)
        return super().__new__(cls)

    def __init__(
        self,
        *,
        inputs: Mapping[str, int] | Sequence[Port] = (),
        outputs: Mapping[str, int] | Sequence[Port] = (),
        feedthrough: bool | Mapping[str, Iterable[str]] = True,
        sample_time: SampleTime | float | None = None,
        continuous_states: int = 0,
        zero_crossings: int = 0,
    ) -> None:
        for what, count in (
            ("continuous_states", continuous_states),
            ("zero_crossings", zero_crossings),
        ):
            if not isinstance(count, int) or isinstance(count, bool) or count < 0:
                raise DiagramError(f"{what} must be a whole number >= 0, got {count!r}")
        #: Leading components of the state that the solver integrates between ticks.
        self.continuous_states: int = continuous_states
        #: Number of zero-crossing surfaces (events the solver locates in time).
        self.zero_crossing_count: int = zero_crossings
        self.input_ports: tuple[Port, ...] = _ports(inputs)
        self.output_ports: tuple[Port, ...] = _ports(outputs)
        _check_unique(self.input_ports, "input")
        _check_unique(self.output_ports, "output")
        self._inputs_by_name = {p.name: p for p in self.input_ports}
        self._outputs_by_name = {p.name: p for p in self.output_ports}
        self.feedthrough_map: dict[str, frozenset[str]] = self._feedthrough(feedthrough)
        if sample_time is not None and not isinstance(sample_time, SampleTime):
            sample_time = SampleTime(float(sample_time))
        self.sample_time: SampleTime | None = sample_time
        if self.is_continuous and sample_time is not None:
            raise SampleTimeError(
                f"{self._kind()} has continuous states or zero crossings and a sample time of "
                f"{sample_time.period!r} s; a continuous block runs at every tick (no sample time)"
            )

    # -- declared structure -------------------------------------------------------------------

    def input_port(self, name: str) -> Port:
        """The input port called ``name``; DiagramError listing the ports otherwise."""
        port = self._inputs_by_name.get(name)
        if port is not None:
            return port
        raise DiagramError(
            f"{self._kind()} has no input port {name!r}; its inputs are {_names(self.input_ports)}",
            port=name,
        )

    def output_port(self, name: str) -> Port:
        """The output port called ``name``; DiagramError listing the ports otherwise."""
        port = self._outputs_by_name.get(name)
        if port is not None:
            return port
        raise DiagramError(
            f"{self._kind()} has no output port {name!r}; its outputs are "
            f"{_names(self.output_ports)}",
            port=name,
        )

    @property
    def has_direct_feedthrough(self) -> bool:
        """True when some output depends directly on some input."""
        return any(self.feedthrough_map.values())

    @property
    def is_continuous(self) -> bool:
        """True when the solver integrates part of the state or locates events of the block."""
        return self.continuous_states > 0 or self.zero_crossing_count > 0

    @property
    def has_state(self) -> bool:
        """True when the block carries a state that ``update`` advances."""
        return len(self.initial_state()) > 0

    def parameters(self) -> dict[str, Any]:
        """The constructor arguments that rebuild this block, by name."""
        params = {}
        for name, p in inspect.signature(type(self).__init__).parameters.items():
            if name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            if not hasattr(self, name):
                raise ParameterError(
                    f"{type(self).__name__} does not keep its parameter {name!r} as an attribute"
                )
            params[name] = getattr(self, name)
        return params

    @property
    def members(self) -> int | None:
        """The number of members this block's parameters carry, or None for shared values."""
        return None

    # -- life in a run ------------------------------------------------------------------------

    def initial_state(self) -> State:
        """The state at t = 0: a tuple of components (empty for a stateless block)."""
        return ()

    def initial_output(self) -> tuple:
        """Output values before the block's first hit (blocks with an offset): zeros."""
        return tuple((0.0,) * port.width for port in self.output_ports)

    def output(self, t: float, state: State, inputs: Sequence[PortValue]) -> tuple:
        """Output port values at a hit at time ``t`` (s)."""
        raise NotImplementedError(f"{type(self).__name__} does not define output()")

    def update(self, t: float, state: State, inputs: Sequence[PortValue]) -> State:
        """The state at the next hit. Stateless blocks keep the default."""
        return state

    # -- continuous time ----------------------------------------------------------------------

    def derivatives(self, t: float, state: State, inputs: Sequence[PortValue]) -> tuple:
        """d/dt of the first ``continuous_states`` state components at time ``t`` (s)."""
        raise NotImplementedError(f"{type(self).__name__} does not define derivatives()")

    def zero_crossings(self, t: float, state: State, inputs: Sequence[PortValue]) -> tuple:
        """The event surfaces at time ``t``: an event happens where one changes sign."""
        return ()

    def on_crossing(
        self, t: float, state: State, inputs: Sequence[PortValue], crossed: Sequence[Component]
    ) -> State:
        """The state just after the event at ``t``; ``crossed[i]`` is +1, -1 or 0 (see above)."""
        return state

    # -- time events --------------------------------------------------------------------------

    @property
    def has_time_events(self) -> bool:
        """Whether this source's outputs switch only at the times :meth:`next_time_event` gives.

        A block that says so (a step, a pulse, a table held between its samples) has no
        inputs, no state and no sample time, and its outputs are constant from one of those
        times up to the next, ``output`` at a switching time giving the value after it. The
        solver then ends a step exactly at each switch and holds the outputs in between,
        instead of evaluating the block at every stage and stepping across the jump.
        """
        return False

    def next_time_event(self, t: float) -> float:
        """The first switching time after ``t`` (s); ``math.inf`` when none is left."""
        return math.inf

    # -- helpers ------------------------------------------------------------------------------

    def _feedthrough(self, spec: bool | Mapping[str, Iterable[str]]) -> dict[str, frozenset[str]]:
        all_inputs = frozenset(p.name for p in self.input_ports)
        if spec is True:
            return {p.name: all_inputs for p in self.output_ports}
        if spec is False:
            return {p.name: frozenset() for p in self.output_ports}
        result = {p.name: frozenset() for p in self.output_ports}
        for out, ins in spec.items():
            self.output_port(out)
            deps = frozenset(ins)
            for name in deps:
                self.input_port(name)
            result[out] = deps
        return result

    def _kind(self) -> str:
        return f"block type {self.type_name or type(self).__name__!r}"

    def __repr__(self) -> str:
        return (
            f"<{type(self).__name__} in={_names(self.input_ports)} out={_names(self.output_ports)}>"
        )


def constructor_keywords(cls: type[Block]) -> tuple[str, ...] | None:
    """The keywords the constructor of ``cls`` takes, in order (None: any, a ``**kwargs``)."""
    return _keywords(cls.__init__)


@functools.cache
def _keywords(init: Callable[..., None]) -> tuple[str, ...] | None:
    """The keywords of an ``__init__``, read once per function (not per class: a class's
    ``__init__`` may be replaced, and the answer with it)."""
    keywords = []
    for name, p in inspect.signature(init).parameters.items():
        if p.kind is p.VAR_KEYWORD:
            return None
        if name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            keywords.append(name)
    return tuple(keywords)


def unknown_parameter(cls: type[Block], given: str) -> UnknownParameterError:
    """The error for a keyword ``given`` that the constructor of ``cls`` does not take.

    The one answer to that mistake, in a program and in a diagram file alike: the
    parameters the block takes, and the closest of them.
    """
    parameters = constructor_keywords(cls) or ()
    close = similar(given, parameters, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    listing = ", ".join(parameters) or "(none)"
    return UnknownParameterError(
        f"{cls.type_name or cls.__name__} has no parameter {given!r}{hint} "
        f"(its parameters: {listing})",
        parameter=given,
        suggestion=close[0] if close else None,
        parameters=parameters,
    )


def _ports(spec: Mapping[str, int] | Sequence[Port]) -> tuple[Port, ...]:
    if isinstance(spec, Mapping):
        return tuple(Port(name, width) for name, width in spec.items())
    return tuple(spec)


def _check_unique(ports: tuple[Port, ...], kind: str) -> None:
    seen: set[str] = set()
    for port in ports:
        if port.name in seen:
            raise DiagramError(f"two {kind} ports are called {port.name!r}", port=port.name)
        seen.add(port.name)


def _names(ports: Sequence[Port]) -> str:
    if not ports:
        return "(none)"
    return ", ".join(f"{p.name} ({p.width})" for p in ports)
