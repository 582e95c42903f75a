"""Properties of the engine, checked on random diagrams against a reference written here.

The reference simulator (:func:`reference_run`) shares no code with the scheduler: it
computes which blocks hit at a tick with ``(k - offset) % period == 0 and k >= offset``,
evaluates each output on demand (a block asks for the outputs its feedthrough inputs read,
recursively, in whatever order the blocks come), holds every output between hits in its own
table (zero before the first hit), and calls the blocks' plain ``output``/``update``
methods, never their kernels or emitted source. Inputs a block declares it does not feed
through are handed to its ``output`` as NaN, so a block that reads one anyway is caught.

Every comparison is exact (``np.array_equal``): the library blocks' plain methods, their
kernels and their emitted source perform the same floating-point operations in the same
order (a sum starts from the first term, a coefficient of ±1 is an exact addition), so no
tolerance is needed and none is used.

Hypothesis draws the diagrams: random DAGs of sources, gains (scalar and matrix), signed
sums, saturations, mux/demux, stable LTI blocks (continuous tf/ss sampled by zoh, foh or
tustin at random multiples of the base step), zero-order holds with random periods and
offsets, unit delays (which close random feedback loops), Python callables, and recorders
at random rates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any

import control
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blocks import Diagram, Members, Simulator
from blocks.engine.recorder import Recorder
from blocks.errors import AlgebraicLoopError, BlockFailure, NonFiniteError, SimulationError
from blocks.library import (
    LTI,
    Constant,
    Demux,
    DiscreteCallable,
    FunctionBlock,
    Gain,
    Mux,
    Saturation,
    Sine,
    Step,
    Sum,
    UnitDelay,
    ZeroOrderHold,
)

BASE_STEPS = (0.01, 0.1, 0.002)
SETTINGS = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}


# -- the reference simulator ----------------------------------------------------------------


class ReferenceLoop(Exception):
    """The reference met a block that needs its own output in the same tick."""


@dataclass
class Reference:
    """What the reference computed: recorder rows by signal, and where it stopped."""

    rows: dict[str, list[tuple[int, tuple[float, ...]]]]
    stopped_at: int | None  # the tick of the first non-finite value, or None


def reference_rates(diagram: Diagram, base_step: float) -> dict[str, tuple[int, int]]:
    """Each block's (period, offset) in ticks; a block without a sample time runs every tick."""
    rates = {}
    for name, block in diagram.blocks.items():
        sample = block.sample_time
        if sample is None:
            rates[name] = (1, 0)
        else:
            rates[name] = (round(sample.period / base_step), round(sample.offset / base_step))
    return rates


class OnDemand:
    """The outputs of one tick, each computed when first asked for (recursively)."""

    def __init__(self, blocks, driver, values, states, hits, t) -> None:
        self.blocks, self.driver, self.values = blocks, driver, values
        self.states, self.hits, self.t = states, hits, t
        self.done: set[str] = set()

    def __call__(self, name: str, asking: set[str]) -> None:
        if name in self.done:
            return
        if name in asking:
            raise ReferenceLoop(name)
        block = self.blocks[name]
        reads = set().union(*block.feedthrough_map.values())
        inputs = []
        for port in block.input_ports:
            source = self.driver[(name, port.name)]
            if port.name in reads:
                if source[0] in self.hits:
                    self(source[0], asking | {name})
                inputs.append(self.values[source])
            else:
                inputs.append((math.nan,) * port.width)
        outputs = block.output(self.t, self.states[name], inputs)
        assert len(outputs) == len(block.output_ports)
        for port, value in zip(block.output_ports, outputs, strict=True):
            self.values[(name, port.name)] = tuple(value)
        self.done.add(name)


def reference_run(diagram: Diagram, base_step: float, n_ticks: int) -> Reference:
    """Run ``diagram`` for ticks 0 .. n_ticks-1 by brute force (see the module docstring)."""
    blocks = diagram.blocks
    driver = {
        (c.target.block, c.target.port): (c.source.block, c.source.port)
        for c in diagram.connections
    }
    rates = reference_rates(diagram, base_step)
    values = {
        (name, port.name): (0.0,) * port.width
        for name, block in blocks.items()
        for port in block.output_ports
    }
    states = {name: tuple(block.initial_state()) for name, block in blocks.items()}
    rows: dict[str, list] = {}
    # Blocks in reverse order of addition: any order must do, the engine's is not copied.
    computing = [n for n in reversed(blocks) if not isinstance(blocks[n], Recorder)]
    for k in range(n_ticks):
        t = k * base_step
        hits = {n for n, (p, o) in rates.items() if k >= o and (k - o) % p == 0}
        evaluate = OnDemand(blocks, driver, values, states, hits, t)
        for name in computing:
            if name in hits:
                evaluate(name, set())
        for name, block in blocks.items():
            if isinstance(block, Recorder) and name in hits:
                for signal, port in zip(block.signals, block.input_ports, strict=True):
                    rows.setdefault(signal, []).append((k, values[driver[(name, port.name)]]))
        new_states = {
            name: tuple(
                blocks[name].update(
                    t,
                    states[name],
                    [values[driver[(name, p.name)]] for p in blocks[name].input_ports],
                )
            )
            for name in hits
            if states[name]
        }
        states.update(new_states)
        every = [x for v in values.values() for x in v] + [x for s in states.values() for x in s]
        if not all(math.isfinite(x) for x in every):
            return Reference(rows, k)
    return Reference(rows, None)


def reference_has_loop(diagram: Diagram) -> bool:
    """Whether some block needs, through feedthrough inputs only, its own output in one tick."""
    needs: dict[str, set[str]] = {n: set() for n in diagram.blocks}
    for c in diagram.connections:
        block = diagram.blocks[c.target.block]
        if any(c.target.port in deps for deps in block.feedthrough_map.values()):
            needs[c.target.block].add(c.source.block)
    state: dict[str, str] = {}

    def cyclic(name: str) -> bool:
        if state.get(name) == "open":
            return True
        if state.get(name) == "closed":
            return False
        state[name] = "open"
        found = any(cyclic(m) for m in needs[name])
        state[name] = "closed"
        return found

    return any(cyclic(n) for n in diagram.blocks)


def assert_matches_reference(results, ref: Reference, base_step: float) -> None:
    """Every recorded signal and its time base equal the reference's rows exactly."""
    assert set(results.signals) == set(ref.rows)
    for signal, rows in ref.rows.items():
        expected = np.array([v for _, v in rows], dtype=float)
        ticks = np.array([k for k, _ in rows], dtype=float)
        got = results[signal]
        assert got.shape == expected.shape, signal
        assert np.array_equal(got, expected, equal_nan=True), signal
        assert np.array_equal(results.times[signal], ticks * base_step), signal


# -- random diagrams ------------------------------------------------------------------------


class PerMember(list):
    """A parameter value per member; a single run of member i takes entry i."""


def resolve(value: Any, member: int | None) -> Any:
    if isinstance(value, PerMember):
        return Members(list(value)) if member is None else value[member]
    return value


@dataclass
class Node:
    """One block of a random diagram: how to build it and what drives its inputs."""

    name: str
    kind: str
    params: dict
    inputs: list[tuple[str, int]]  # (port, width)
    outputs: list[tuple[str, int]]
    drivers: list[str | None]  # "block.port" per input; None until wired


@dataclass
class Spec:
    """A random diagram, buildable as a single run or (with PerMember values) a members run."""

    base_step: float
    ticks: int  # the run lasts ticks * base_step, so it computes ticks + 1 ticks
    multirate: bool = False
    nodes: list[Node] = field(default_factory=list)
    recorders: list[tuple[int | None, list[str]]] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return self.ticks * self.base_step

    def build(self, member: int | None = None) -> Diagram:
        d = Diagram("property")
        for node in self.nodes:
            params = {k: resolve(v, member) for k, v in node.params.items()}
            d.add(node.name, CONSTRUCTORS[node.kind](**params))
        for node in self.nodes:
            for (port, _), source in zip(node.inputs, node.drivers, strict=True):
                d.connect(source, f"{node.name}.{port}")
        for i, (period, signals) in enumerate(self.recorders):
            dt = None if period is None else period * self.base_step
            d.record(*signals, recorder=f"rec{i}", period=dt)
        return d


def squash(t, u):
    """A bounded nonlinear function of its input and of time (floats or member arrays)."""
    return [x / (1.0 + abs(x)) + 0.01 * t for x in u]


def leak_output(t, x, u):
    return (tuple(x),)


def leak_through_output(t, x, u):
    return (tuple(a + b for a, b in zip(x, u[0], strict=True)),)


def split_output(t, x, u):
    """y1 = x + u feeds u through; y2 = x does not."""
    return (tuple(a + b for a, b in zip(x, u[0], strict=True)), tuple(x))


def leak_update(t, x, u):
    return tuple(0.9 * a + 0.1 * b for a, b in zip(x, u[0], strict=True))


class Poison:
    """y = u except at tick ``k`` (of a base step ``dt``), where component ``j`` is NaN."""

    def __init__(self, k: int, j: int, dt: float) -> None:
        self.k, self.j, self.dt = k, j, dt

    def __call__(self, t, u):
        hit = round(t / self.dt) == self.k
        return [math.nan if hit and i == self.j else x for i, x in enumerate(u)]

    def update(self, t, x, u):
        hit = round(t / self.dt) == self.k
        return tuple(math.nan if hit and i == self.j else b for i, b in enumerate(u[0]))

    def fail(self, t, u):
        """y = u, but raises at tick ``k``."""
        if round(t / self.dt) == self.k:
            raise ZeroDivisionError(f"poisoned at tick {self.k}")
        return list(u)


CONSTRUCTORS = {
    "constant": Constant,
    "step": Step,
    "sine": Sine,
    "gain": Gain,
    "sum": Sum,
    "saturation": Saturation,
    "mux": Mux,
    "demux": Demux,
    "lti": LTI,
    "hold": ZeroOrderHold,
    "delay": UnitDelay,
    "function": FunctionBlock,
    "callable": DiscreteCallable,
}


class Builder:
    """Draws a random diagram node by node.

    Feedthrough blocks read outputs that exist already (a DAG); blocks without
    feedthrough (unit delays, strictly proper LTI blocks, callables with a state) are wired
    last, to any output, which closes feedback loops through them. With ``late`` > 0 a
    feedthrough block's input is wired last too with that probability, which may close an
    algebraic loop.
    """

    def __init__(
        self, draw, *, multirate: bool, callables: bool, members: int | None, late: float = 0.0
    ) -> None:
        self.draw = draw
        self.multirate = multirate
        self.callables = callables
        self.members = members
        self.late = late
        self.base_step = draw(st.sampled_from(BASE_STEPS))
        self.spec = Spec(self.base_step, draw(st.integers(5, 40)), multirate)
        self.signals: list[tuple[str, int]] = []
        self.rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))

    # draws
    def number(self, lo: float = -2.0, hi: float = 2.0) -> float:
        return self.draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))

    def numbers(self, n: int, lo: float = -2.0, hi: float = 2.0) -> list[float]:
        return [self.number(lo, hi) for _ in range(n)]

    def period(self) -> int:
        return self.draw(st.integers(1, 4)) if self.multirate else 1

    def per_member(self, make) -> Any:
        """A value from ``make()``, or one per member (a members run, half the time)."""
        if self.members and self.draw(st.booleans()):
            return PerMember(make() for _ in range(self.members))
        return make()

    # wiring
    def pick(self, width: int) -> str:
        choices = [s for s, w in self.signals if w == width]
        if not choices:
            return self.constant(width)
        return self.draw(st.sampled_from(choices))

    def any_signal(self, min_width: int = 1) -> tuple[str, int]:
        choices = [(s, w) for s, w in self.signals if w >= min_width]
        if not choices:
            width = self.draw(st.integers(min_width, 3))
            return self.constant(width), width
        return self.draw(st.sampled_from(choices))

    def add(
        self,
        kind: str,
        params: dict,
        inputs: list,
        outputs: list,
        drivers: list,
        *,
        breaks: bool = False,
    ) -> Node:
        """Add a node; a driver of None is wired last (always for blocks that break loops)."""
        final = []
        for (_, width), source in zip(inputs, drivers, strict=True):
            if breaks or (self.late and self.draw(st.floats(0.0, 1.0)) < self.late):
                final.append(None)
            else:
                final.append(source if source is not None else self.pick(width))
        node = Node(f"{kind}{len(self.spec.nodes)}", kind, params, inputs, outputs, final)
        self.spec.nodes.append(node)
        self.signals += [(f"{node.name}.{p}", w) for p, w in outputs]
        return node

    def finish(self) -> Spec:
        for node in self.spec.nodes:
            node.drivers = [
                source if source is not None else self.pick(width)
                for (_, width), source in zip(node.inputs, node.drivers, strict=True)
            ]
        self.record()
        return self.spec

    def record(self) -> None:
        n = self.draw(st.integers(1, 3))
        periods = [
            None if not self.multirate else self.draw(st.sampled_from([None, 1, 2, 3]))
            for _ in range(n)
        ]
        groups: list[list[str]] = [[] for _ in range(n)]
        for signal, _ in self.signals:
            groups[self.draw(st.integers(0, n - 1))].append(signal)
        self.spec.recorders = [(p, g) for p, g in zip(periods, groups, strict=True) if g]

    # blocks
    def constant(self, width: int) -> str:
        value = self.per_member(lambda: self.numbers(width))
        node = self.add("constant", {"value": value}, [], [("y", width)], [])
        return f"{node.name}.y"

    def source(self) -> None:
        kind = self.draw(st.sampled_from(["constant", "step", "sine"]))
        width = self.draw(st.integers(1, 3))
        if kind == "constant":
            self.constant(width)
        elif kind == "step":
            steps = self.draw(st.integers(0, self.spec.ticks))
            params = {
                "step_time": steps * self.base_step,
                "initial": self.numbers(width),
                "final": self.number(),
                "width": width,
            }
            self.add("step", params, [], [("y", width)], [])
        else:
            params = {
                "amplitude": self.number(),
                "frequency": self.number(0.0, 5.0),
                "phase": self.number(-3.0, 3.0),
                "bias": self.number(),
                "width": width,
            }
            self.add("sine", params, [], [("y", width)], [])

    def block(self) -> None:
        kinds = ["gain", "gain", "sum", "saturation", "mux", "demux", "lti", "lti", "hold"]
        kinds += ["delay", "delay"]
        if self.callables:
            kinds += ["function", "callable", "split"]
        kind = self.draw(st.sampled_from(kinds))
        getattr(self, f"add_{kind}")()

    def add_gain(self, source: tuple[str, int] | None = None, rows: int | None = None) -> Node:
        signal, width = source or self.any_signal()
        if rows is None and self.draw(st.booleans()):
            params = {"K": self.per_member(self.number), "width": width}
            out = width
        else:
            out = rows or self.draw(st.integers(1, 3))
            params = {"K": self.per_member(lambda: [self.numbers(width) for _ in range(out)])}
        return self.add("gain", params, [("u", width)], [("y", out)], [signal])

    def add_sum(self) -> None:
        signal, width = self.any_signal()
        signs = self.draw(st.text("+-", min_size=1, max_size=3))
        inputs = [(f"u{i + 1}", width) for i in range(len(signs))]
        drivers = [signal] + [None] * (len(signs) - 1)
        drivers = [d if d is not None else self.pick(width) for d in drivers]
        self.add("sum", {"signs": signs, "width": width}, inputs, [("y", width)], drivers)

    def add_saturation(self, source: tuple[str, int] | None = None) -> Node:
        signal, width = source or self.any_signal()
        lower = self.numbers(width, -1.5, 0.0) if self.draw(st.booleans()) else self.number(-1, 0)
        params = {"lower": lower, "upper": self.number(0.0, 1.5), "width": width}
        return self.add("saturation", params, [("u", width)], [("y", width)], [signal])

    def add_mux(self) -> None:
        drivers, widths = [], []
        for _ in range(self.draw(st.integers(1, 3))):
            signal, width = self.any_signal()
            if sum(widths) + width > 5:
                break
            drivers.append(signal)
            widths.append(width)
        inputs = [(f"u{i + 1}", w) for i, w in enumerate(widths)]
        self.add("mux", {"widths": widths}, inputs, [("y", sum(widths))], drivers)

    def add_demux(self) -> None:
        signal, width = self.any_signal(min_width=2)
        cut = sorted(set(self.draw(st.lists(st.integers(1, width - 1), min_size=1, max_size=2))))
        bounds = [0, *cut, width]
        widths = [b - a for a, b in pairwise(bounds)]
        outputs = [(f"y{i + 1}", w) for i, w in enumerate(widths)]
        self.add("demux", {"widths": widths}, [("u", width)], outputs, [signal])

    def add_hold(self) -> None:
        signal, width = self.any_signal()
        period = self.period()
        offset = self.draw(st.integers(0, period - 1))
        params = {"dt": period * self.base_step, "width": width, "offset": offset * self.base_step}
        self.add("hold", params, [("u", width)], [("y", width)], [signal])

    def add_delay(self) -> None:
        width = self.draw(st.integers(1, 3))
        period = self.period()
        params = {
            "width": width,
            "initial": self.per_member(lambda: self.numbers(width)),
            "dt": None if period == 1 and self.draw(st.booleans()) else period * self.base_step,
        }
        self.add("delay", params, [("u", width)], [("y", width)], [None], breaks=True)

    def add_lti(self) -> None:
        signal, width = self.any_signal()
        if width == 1 and self.draw(st.booleans()):
            order = self.draw(st.integers(1, 3))
            poles = -self.rng.uniform(0.3, 5.0, size=order)
            num = self.rng.normal(size=self.draw(st.integers(1, order + 1)))
            system = control.tf(list(num), list(np.poly(poles)))
        else:
            n, p = self.draw(st.integers(1, 3)), self.draw(st.integers(1, 2))
            m = self.rng.normal(size=(n, n))
            a = m - (np.max(np.linalg.eigvals(m).real) + self.rng.uniform(0.2, 2.0)) * np.eye(n)
            b, c = self.rng.normal(size=(n, width)), self.rng.normal(size=(p, n))
            d = (
                self.rng.normal(size=(p, width))
                if self.draw(st.booleans())
                else np.zeros((p, width))
            )
            system = control.ss(a, b, c, d)
        params = {
            "system": system,
            "dt": self.period() * self.base_step,
            "method": self.draw(st.sampled_from(["zoh", "foh", "tustin"])),
        }
        block = LTI(**params)
        outputs = [(p.name, p.width) for p in block.output_ports]
        breaks = not block.has_direct_feedthrough
        self.add("lti", params, [("u", width)], outputs, [signal], breaks=breaks)

    def add_function(self) -> None:
        signal, width = self.any_signal()
        params = {"function": squash, "inputs": {"u": width}, "outputs": {"y": width}}
        self.add("function", params, [("u", width)], [("y", width)], [signal])

    def add_callable(self) -> None:
        width = self.draw(st.integers(1, 3))
        through = self.draw(st.booleans())
        params = {
            "output": leak_through_output if through else leak_output,
            "update": leak_update,
            "initial_state": self.numbers(width),
            "inputs": {"u": width},
            "outputs": {"y": width},
            "feedthrough": through,
        }
        signal = self.pick(width)
        self.add("callable", params, [("u", width)], [("y", width)], [signal], breaks=not through)

    def add_split(self) -> None:
        """A callable whose outputs differ in feedthrough: y1 depends on u, y2 does not."""
        signal, width = self.any_signal()
        params = {
            "output": split_output,
            "update": leak_update,
            "initial_state": self.numbers(width),
            "inputs": {"u": width},
            "outputs": {"y1": width, "y2": width},
            "feedthrough": {"y1": ["u"]},
        }
        self.add("callable", params, [("u", width)], [("y1", width), ("y2", width)], [signal])

    def add_poison(self, kind: str) -> Node:
        """A block that makes component j of its output (or state) NaN, or raises, at a tick."""
        signal, width = self.any_signal()
        poison = Poison(
            self.draw(st.integers(0, self.spec.ticks)),
            self.draw(st.integers(0, width - 1)),
            self.base_step,
        )
        if kind in ("output", "raise"):
            function = poison if kind == "output" else poison.fail
            params = {"function": function, "inputs": {"u": width}, "outputs": {"y": width}}
        else:
            params = {
                "output": leak_output,
                "update": poison.update,
                "initial_state": [0.0] * width,
                "inputs": {"u": width},
                "outputs": {"y": width},
                "feedthrough": False,
            }
        node = self.add(
            "callable" if kind == "state" else "function",
            params,
            [("u", width)],
            [("y", width)],
            [signal],
        )
        node.poison = poison
        return node


@st.composite
def diagrams(draw, *, multirate=True, callables=False, members=None, late=0.0, size=8):
    """A random diagram as a :class:`Spec`."""
    b = Builder(draw, multirate=multirate, callables=callables, members=members, late=late)
    for _ in range(draw(st.integers(1, 3))):
        b.source()
    for _ in range(draw(st.integers(1, size))):
        b.block()
    return b.finish()


# -- 1. the engine equals the reference ------------------------------------------------------


@settings(max_examples=100, **SETTINGS)
@given(diagrams(multirate=True, callables=True))
def test_multirate_runs_equal_the_reference(spec: Spec):
    diagram = spec.build()
    assert not reference_has_loop(diagram)
    ref = reference_run(diagram, spec.base_step, spec.ticks + 1)
    assert ref.stopped_at is None
    for fused in (True, False):
        sim = Simulator(spec.build(), base_step=spec.base_step, fused=fused)
        assert_matches_reference(sim.run(spec.duration), ref, spec.base_step)


@settings(max_examples=80, **SETTINGS)
@given(diagrams(multirate=False, callables=True))
def test_single_rate_runs_equal_the_reference(spec: Spec):
    diagram = spec.build()
    ref = reference_run(diagram, spec.base_step, spec.ticks + 1)
    assert ref.stopped_at is None
    sim = Simulator(diagram, base_step=spec.base_step)
    assert sim.fused_source is not None  # the fast path is what is checked here
    assert_matches_reference(sim.run(spec.duration), ref, spec.base_step)


# -- 2. fused equals interpreted, bit for bit ------------------------------------------------


@settings(max_examples=60, **SETTINGS)
@given(diagrams(multirate=False, callables=True))
def test_fused_equals_interpreted_bit_for_bit(spec: Spec):
    fused = Simulator(spec.build(), base_step=spec.base_step)
    plain = Simulator(spec.build(), base_step=spec.base_step, fused=False)
    assert fused.fused_source is not None and plain.fused_source is None
    a, b = fused.run(spec.duration), plain.run(spec.duration)
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        assert np.array_equal(a[name], b[name]), name
        assert np.array_equal(a.times[name], b.times[name]), name
    # The run states after the same number of ticks agree too, held outputs and states.
    sa, sb = fused.initial_state(), plain.initial_state()
    fused.advance(sa, spec.ticks + 1)
    plain.advance(sb, spec.ticks + 1)
    assert sa.k == sb.k
    assert np.array_equal(np.array(_flat(sa.values)), np.array(_flat(sb.values)))
    assert np.array_equal(np.array(_flat(sa.states)), np.array(_flat(sb.states)))


@settings(max_examples=5, **SETTINGS)  # each example compiles (~2 s): a few in the suite
@given(diagrams(multirate=True, callables=False))
def test_compiled_equals_interpreted_bit_for_bit_faults_included(spec: Spec):
    """Random multi-rate diagrams compiled by numba: the same rows, or the same fault."""
    outcomes = []
    for engine in ("compiled", "interpreted"):
        try:
            outcomes.append((Simulator(spec.build(), base_step=spec.base_step, engine=engine)
                             .run(spec.duration), None))  # fmt: skip
        except SimulationError as exc:
            outcomes.append((exc.results, str(exc)))
    (a, error_a), (b, error_b) = outcomes
    assert error_a == error_b
    for name in b.signals:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


@settings(max_examples=60, **SETTINGS)
@given(
    diagrams(multirate=True, callables=True),
    st.booleans(),
    st.lists(st.integers(1, 7), min_size=1, max_size=8),
)
def test_advancing_in_pieces_equals_one_run(spec: Spec, fused: bool, pieces: list[int]):
    """A run advanced a few ticks at a time (as linearization and progress do) is one run."""
    whole = Simulator(spec.build(), base_step=spec.base_step, fused=fused)
    parts = Simulator(spec.build(), base_step=spec.base_step, fused=fused)
    n = spec.ticks + 1
    logs_whole = {name: [] for name in whole.plan.recorders}
    logs_parts = {name: [] for name in parts.plan.recorders}
    sw, sp = whole.initial_state(), parts.initial_state()
    whole.advance(sw, n, logs_whole)
    for size in pieces:
        parts.advance(sp, min(n, sp.k + size), logs_parts)
    while sp.k < n:
        parts.step(sp)  # without logs: the rows of these ticks are not kept
    assert sp.k == sw.k == n
    assert np.array_equal(np.array(_flat(sp.values)), np.array(_flat(sw.values)))
    assert np.array_equal(np.array(_flat(sp.states)), np.array(_flat(sw.states)))
    last = min(n, sum(pieces))
    for name, rows in logs_parts.items():
        expected = [row for row in logs_whole[name] if row[0] < last]
        assert np.array_equal(np.array(rows), np.array(expected)), name


def _flat(rows: list[tuple]) -> list[float]:
    return [x for row in rows for x in row]


# -- 3. a members run equals the single runs -------------------------------------------------


@settings(max_examples=40, **SETTINGS)
@given(
    st.integers(2, 3).flatmap(lambda n: st.tuples(st.just(n), diagrams(callables=True, members=n)))
)
def test_members_run_equals_single_runs_bit_for_bit(case):
    n, spec = case
    batch = Simulator(spec.build(), base_step=spec.base_step, members=n).run(spec.duration)
    assert batch.members == n
    for i in range(n):
        one = Simulator(spec.build(i), base_step=spec.base_step).run(spec.duration)
        assert batch.signals.keys() == one.signals.keys()
        for name in one.signals:
            assert batch[name].shape == (n, *one[name].shape), name
            assert np.array_equal(batch[name][i], one[name]), (i, name)


# -- 4. algebraic loops ----------------------------------------------------------------------


def assert_real_cycle(diagram: Diagram, err: AlgebraicLoopError) -> None:
    """Each consecutive pair (wrapping round) is a wire or a declared feedthrough.

    When no cycle of ports exists but the blocks still cannot be ordered (a block whose
    outputs differ in feedthrough), the error says so, and a pair inside a block may
    instead be a feedthrough input and an output computed in the same call.
    """
    cycle = err.cycle
    in_one_call = "computes all its outputs in one call" in str(err)
    wires = {(str(c.source), str(c.target)) for c in diagram.connections}
    assert len(cycle) >= 2 and len(set(cycle)) == len(cycle), cycle
    for a, b in zip(cycle, cycle[1:] + cycle[:1], strict=True):
        block_a, port_a = a.split(".")
        block_b, port_b = b.split(".")
        deps = diagram.blocks[block_a].feedthrough_map
        if block_a == block_b and port_b in deps:
            reads = set().union(*deps.values()) if in_one_call else deps[port_b]
            assert port_a in reads, (a, b, cycle)
        else:
            assert (a, b) in wires, (a, b, cycle)
    assert " -> ".join([*cycle, cycle[0]]) in str(err)


@settings(max_examples=100, **SETTINGS)
@given(diagrams(multirate=True, callables=True, late=0.5))
def test_refused_exactly_when_there_is_an_algebraic_loop(spec: Spec):
    diagram = spec.build()
    loop = reference_has_loop(diagram)
    try:
        sim = Simulator(diagram, base_step=spec.base_step)
    except AlgebraicLoopError as err:
        assert loop, "refused a diagram without an algebraic loop"
        assert_real_cycle(diagram, err)
        return
    assert not loop, "accepted a diagram with an algebraic loop"
    ref = reference_run(diagram, spec.base_step, spec.ticks + 1)
    assert ref.stopped_at is None
    assert_matches_reference(sim.run(spec.duration), ref, spec.base_step)


@st.composite
def looped_diagrams(draw):
    """A random diagram in which one feedthrough block's input is wired from its own output."""
    b = Builder(draw, multirate=draw(st.booleans()), callables=True, members=None)
    for _ in range(draw(st.integers(1, 2))):
        b.source()
    for _ in range(draw(st.integers(0, 5))):
        b.block()
    start = b.add_saturation() if draw(st.booleans()) else b.add_gain()
    ((_, width),) = start.inputs
    signal = (f"{start.name}.{start.outputs[0][0]}", start.outputs[0][1])
    for _ in range(draw(st.integers(0, 3))):
        step = b.add_saturation(signal) if draw(st.booleans()) else b.add_gain(signal)
        signal = (f"{step.name}.{step.outputs[0][0]}", step.outputs[0][1])
        b.block()  # unrelated blocks in between
    close = b.add_gain(signal, rows=width)
    start.drivers[0] = f"{close.name}.y"
    return b.finish()


@settings(max_examples=80, **SETTINGS)
@given(looped_diagrams())
def test_a_feedthrough_cycle_is_refused_naming_a_real_cycle(spec: Spec):
    diagram = spec.build()
    assert reference_has_loop(diagram)
    with pytest.raises(AlgebraicLoopError) as info:
        Simulator(diagram, base_step=spec.base_step)
    assert_real_cycle(diagram, info.value)


# -- 5. a non-finite value stops the run where it appears ------------------------------------


@st.composite
def poisoned_diagrams(draw):
    """A diagram with one block that turns NaN (output or state) or raises at a random tick."""
    b = Builder(draw, multirate=draw(st.booleans()), callables=True, members=None)
    for _ in range(draw(st.integers(1, 2))):
        b.source()
    before, after = draw(st.integers(0, 4)), draw(st.integers(0, 4))
    for _ in range(before):
        b.block()
    kind = draw(st.sampled_from(["output", "state", "raise"]))
    poison = b.add_poison(kind)
    for _ in range(after):
        b.block()
    return b.finish(), poison, kind


@settings(max_examples=80, **SETTINGS)
@given(poisoned_diagrams())
def test_a_fault_stops_both_loops_at_its_tick_naming_its_block(case):
    """A NaN (or an exception) stops fused and interpreted runs alike, keeping the same rows."""
    spec, poison, kind = case
    k = poison.poison.k
    expected = BlockFailure if kind == "raise" else NonFiniteError
    errors = []
    for fused in (True, False):
        sim = Simulator(spec.build(), base_step=spec.base_step, fused=fused)
        if not spec.multirate:
            assert (sim.fused_source is not None) == fused
        with pytest.raises(expected) as info:
            sim.run(spec.duration)
        errors.append(info.value)
    a, b = errors
    port = {"output": "y", "state": "state", "raise": None}[kind]
    for err in errors:
        assert (err.block, err.port, err.time) == (poison.name, port, k * spec.base_step)
        assert f"(tick {k}): block {poison.name!r}" in str(err)
        assert err.results.status == "failed"
    assert str(a) == str(b)
    assert a.results.signals.keys() == b.results.signals.keys()
    for name in a.results.signals:
        assert np.array_equal(a.results[name], b.results[name], equal_nan=True), name
        assert np.array_equal(a.results.times[name], b.results.times[name]), name
    # The rows kept are the reference's up to the tick of the fault: with it for a NaN
    # (recorded before the check), without it for an exception (raised before the records).
    kept = k + 1 if kind != "raise" else k
    ref = reference_run(spec.build(), spec.base_step, kept)
    assert ref.stopped_at == (k if kind != "raise" else None)
    if kept == 0:
        assert all(len(a.results[name]) == 0 for name in a.results.signals)
    else:
        assert_matches_reference(a.results, ref, spec.base_step)


def test_scalar_gain_output_keeps_a_nan_in_its_own_component():
    """A scalar gain is K u_i per component, in its plain ``output`` as in a run.

    Found by the property above: ``Gain.output`` summed the K·I row with 0 · u_j terms,
    so a NaN in one component made every component NaN.
    """
    gain = Gain(2.0, width=3)
    (y,) = gain.output(0.0, (), [(1.0, math.nan, -math.inf)])
    assert y[0] == 2.0 and math.isnan(y[1]) and y[2] == -math.inf
    # output is the one definition: the traced and compiled runs compute exactly this.


def test_a_loop_between_calls_is_spelled_through_the_blocks_on_it():
    """Blocks that wait on each other without a port cycle are refused naming that cycle only.

    Before the fix (found reading the fallback while writing the loop property), ``cycle``
    listed every block that could not be ordered (``after`` here, which only reads the
    loop) instead of the ports of a cycle.
    """
    d = Diagram()
    d.add("c", Constant(1.0))
    split = {"output": split_output, "update": leak_update, "initial_state": [0.0]}
    d.add(
        "a",
        DiscreteCallable(
            **split, inputs={"u": 1}, outputs={"y1": 1, "y2": 1}, feedthrough={"y1": ["u"]}
        ),
    )
    d.add("g", Gain(2.0))
    d.add("s", Sum("++"))
    d.add("after", Gain(3.0))
    for source, target in [
        ("a.y2", "g.u"),
        ("g.y", "s.u1"),
        ("c.y", "s.u2"),
        ("s.y", "a.u"),
        ("a.y1", "after.u"),
    ]:
        d.connect(source, target)
    with pytest.raises(AlgebraicLoopError) as info:
        Simulator(d, base_step=0.1)
    assert info.value.cycle == ["a.u", "a.y2", "g.u", "g.y", "s.u1", "s.y"]
    assert_real_cycle(d, info.value)
    assert "blocks a, g, s depend on each other's outputs" in str(info.value)


def test_huge_finite_values_whose_sum_overflows_are_no_fault_in_either_loop():
    """The per-tick finite check sums every value; an overflow of that sum alone is no fault."""
    runs = []
    for fused in (True, False):
        d = Diagram()
        d.add("a", Constant(1.5e308))
        d.add("b", Constant(1.5e308))
        d.add("z", UnitDelay(initial=1.5e308))
        d.add("g", Gain(-1.0))
        d.connect("a.y", "g.u")
        d.connect("g.y", "z.u")
        d.record("a.y", "b.y", "z.y")
        sim = Simulator(d, base_step=0.1, fused=fused)
        assert (sim.fused_source is not None) == fused
        runs.append(sim.run(1.0))
    fused_run, plain = runs
    assert fused_run.status == plain.status == "completed"
    for name in ("a.y", "b.y", "z.y"):
        assert fused_run[name].shape == (11, 1)
        assert np.array_equal(fused_run[name], plain[name]), name
    assert plain["z.y"][1, 0] == -1.5e308
