"""Array values equal the element-by-element scalar code, in every engine and in C.

``ArrayMath`` computes with :class:`blocks.engine.arrays.Array` (element-wise ops,
products, views, sums, a sorted-table search, a shift buffer); ``ScalarMath`` computes
the same outputs written out as scalar code, element by element, in the order the
arrays promise (a product or a sum adds left to right from the first element). Both run
in one diagram, fed by the same values, and must give the same bits in the interpreted
loop, the generated Python, the numba-compiled loop and the generated C; with arrays
traced as one node each (``SMALL`` lowered to 1, so the generators' loops run) and as
their elements (the default for small arrays). The Jacobian of the array program equals
the scalar program's. The values vary from example to example, the structure not, so the
compiled program is compiled once (its constants are arguments).
"""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blocks import Block, Diagram, Simulator
from blocks.engine import arrays, ops
from blocks.engine.trace.diagram_trace import Layout, trace_plan
from blocks.engine.trace.jacobian import Seeds, differentiate
from blocks.errors import BlockFailure, NonFiniteError
from blocks.library import Lookup1D

from .c_runner import run_c

N = 3  # components of u
WINDOW = 8  # the shift buffer
TABLE = 12  # breakpoints of the table
ROWS = 5  # rows of data the feed cycles through
DT = 0.01
TICKS = 12

PORTS = {"ew": N, "sel": N, "mv": N, "mm": N, "vv": 1, "col": N, "sums": 3, "look": N,
         "cat": 1, "tr": N * N, "pw": 2 * N}  # fmt: skip


class Feed(Block):
    """Row k mod ROWS of its data at hit k: u (N) and a matrix M (N × N), from its state."""

    array_state = True

    def __init__(self, data: np.ndarray) -> None:
        self.data = data
        self._width = data.shape[1]
        super().__init__(outputs={"u": N, "M": N * N}, feedthrough=False)

    def initial_state(self):
        return tuple(self.data.reshape(-1).tolist())

    def output(self, t, state, inputs):
        x = ops.array(state)
        return (tuple(x[:N]), tuple(x[N : self._width]))

    def update(self, t, state, inputs):
        x = ops.array(state)
        return ops.concat(x[self._width :], x[: self._width])  # the next row first


class _Math(Block):
    def __init__(self, K: np.ndarray, b: np.ndarray, v: np.ndarray) -> None:
        self.K, self.b, self.v = K, b, v
        self.s = np.concatenate([(v[1:] - v[:-1]) / (b[1:] - b[:-1]), [0.0]])
        self.s[-1] = self.s[-2]
        super().__init__(inputs={"u": N, "M": N * N}, outputs=PORTS)

    def initial_state(self):
        return tuple(float(i) / 7.0 - 0.3 for i in range(WINDOW))


class ArrayMath(_Math):
    """The outputs, computed with Arrays."""

    array_state = True

    def output(self, t, state, inputs):
        u = ops.array(inputs[0])
        M = ops.array(inputs[1], (N, N))
        x = ops.array(state)
        if ops.any_true(u > 1e300):
            raise ValueError("too large")
        ew = (u * 2.5 - M[0]) / (abs(u) + 1.0)
        sel = ops.where(u > 0.0, ops.sin(u), ops.exp(-u * u))
        col = M[:, 1] + ops.array(self.K) @ u
        sums = (ops.total(x[::2], start=u[0]), ops.total(x[::-1]), ops.total(x[1:7:3]))
        B, V, S = ops.array(self.b), ops.array(self.v), ops.array(self.s)
        look = []
        for uk in u:
            i = ops.search(B, uk)
            look.append(ops.take(V, i) + ops.take(S, i) * (uk - ops.take(B, i)))
        cat = ops.total(ops.concat(u, M[2], 7.0))
        pw = ops.concat(abs(u) ** 1.5, u % 0.7)
        return (tuple(ew), tuple(sel), tuple(M @ u), tuple((M @ M).T[1]), (u @ u,),
                tuple(col), sums, tuple(look), (cat,), tuple(M.T.reshape(N * N)),
                tuple(pw))  # fmt: skip

    def update(self, t, state, inputs):
        return ops.shift(state, inputs[0])


class ScalarMath(_Math):
    """The same outputs, written out element by element as scalar code."""

    def output(self, t, state, inputs):
        u, m, x = list(inputs[0]), list(inputs[1]), list(state)
        M = [m[i * N : (i + 1) * N] for i in range(N)]
        K, b, v, s = self.K.tolist(), self.b.tolist(), self.v.tolist(), self.s.tolist()
        for e in u:
            if ops.any_true(e > 1e300):
                raise ValueError("too large")
        ew = [(u[i] * 2.5 - M[0][i]) / (ops.fabs(u[i]) + 1.0) for i in range(N)]
        sel = [ops.where(e > 0.0, ops.sin(e), ops.exp(-e * e)) for e in u]

        def dot(a, c):
            total = a[0] * c[0]
            for k in range(1, len(a)):
                total = total + a[k] * c[k]
            return total

        def running(values, start):
            for e in values:
                start = start + e
            return start

        mv = [dot(M[i], u) for i in range(N)]
        column = [M[k][1] for k in range(N)]
        mm = [dot(M[j], column) for j in range(N)]  # row 1 of (M M)ᵀ: column 1 of M M
        col = [M[i][1] + dot(K[i], u) for i in range(N)]
        sums = (running(x[::2], u[0]), running(x[-2::-1], x[-1]), running(x[4:7:3], x[1]))
        look = []
        for e in u:  # the chain of comparisons a search stands for
            y = v[-1] + s[-1] * (e - b[-1])
            for i in range(len(b) - 2, -1, -1):
                y = ops.where(e < b[i + 1], v[i] + s[i] * (e - b[i]), y)
            look.append(y)
        cat = running([*u[1:], *M[2], 7.0], u[0])
        tr = [M[j][i] for i in range(N) for j in range(N)]
        pw = [ops.fabs(e) ** 1.5 for e in u] + [e % 0.7 for e in u]
        return (tuple(ew), tuple(sel), tuple(mv), tuple(mm), (dot(u, u),), tuple(col), sums,
                tuple(look), (cat,), tuple(tr), tuple(pw))  # fmt: skip

    def update(self, t, state, inputs):
        return (*inputs[0], *state[:-N])


class Mixer(Block):
    """Arrays ArrayMath computes too (u, u > 0: recorded once, by ArrayMath), with its state."""

    array_state = True

    def __init__(self) -> None:
        super().__init__(inputs={"u": N}, outputs={"y": 2})

    def initial_state(self):
        return tuple(float(i) / 5.0 - 0.4 for i in range(WINDOW))

    def output(self, t, state, inputs):
        u, x = ops.array(inputs[0]), ops.array(state)
        picked = ops.where(u > 0.0, x[:N], -x[:N])
        return ((ops.total(u * x[:N]), ops.total(picked)),)

    def update(self, t, state, inputs):
        return ops.shift(state, inputs[0])


def diagram(seed: int, mixer: bool = False) -> Diagram:
    """ArrayMath and ScalarMath fed alike (and a Mixer, with ``mixer``)."""
    rng = np.random.default_rng(seed)
    data = rng.normal(scale=3.0, size=(ROWS, N + N * N))
    data[0, 0], data[1, 1], data[2, 2] = -0.0, 0.0, 1e-300  # signed zeros, a tiny value
    K = rng.normal(size=(N, N))
    b = np.cumsum(rng.uniform(0.05, 0.5, TABLE)) - 4.0
    v = rng.normal(size=TABLE)
    d = Diagram("arrays")
    d.add("feed", Feed(data))
    d.add("arrays", ArrayMath(K, b, v))
    d.add("scalars", ScalarMath(K, b, v))
    for name in ("arrays", "scalars"):
        d.connect("feed.u", f"{name}.u")
        d.connect("feed.M", f"{name}.M")
        d.record(*(f"{name}.{p}" for p in PORTS))
    if mixer:
        d.add("mixer", Mixer())
        d.connect("feed.u", "mixer.u")
        d.record("mixer.y")
    return d


@contextlib.contextmanager
def small(size: int):
    """Arrays of more than ``size`` elements traced as one node (1: every array)."""
    saved = arrays.SMALL
    arrays.SMALL = size
    try:
        yield
    finally:
        arrays.SMALL = saved


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def assert_twins(signals, engine: str) -> None:
    for port in PORTS:
        mine, theirs = signals[f"arrays.{port}"], signals[f"scalars.{port}"]
        assert np.array_equal(bits(mine), bits(theirs)), (engine, port, mine, theirs)


ENGINES = ("interpreted", "python", "compiled")
SEEDS = st.integers(min_value=0, max_value=2**32 - 1)
SETTINGS = settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("size", [1, arrays.SMALL])
@SETTINGS
@given(seed=SEEDS)
def test_array_ops_equal_the_scalar_code_in_every_engine(size, seed):
    with small(size):
        results = {
            engine: Simulator(diagram(seed), base_step=DT, engine=engine).run((TICKS - 1) * DT)
            for engine in ("interpreted", "python", "compiled")
        }
    reference = results["interpreted"]
    for engine, result in results.items():
        assert result.metadata["engine"] == engine
        assert_twins(result, engine)
        for name in reference.signals:
            assert np.array_equal(bits(result[name]), bits(reference[name])), (engine, name)


@pytest.mark.parametrize("packaging", ["every program shared", "every program inline"])
def test_array_programs_in_every_packaging_of_the_compiled_engine(packaging, monkeypatch):
    """The compiled engine's block programs with arrays (blocks/engine/trace/block_programs.py):
    arrays read from the frame (states, held values) and from the shared constant arrays,
    new array states written back, and arrays one block program computes and a later one
    reads (the mixer's) passed through the frame's scratch part; every block program a
    function of its own (its positions from its index row), then every one written out
    in chunks: the interpreted loop's bits, single and members."""
    from blocks import Members
    from blocks.engine.trace import numba_source

    if packaging == "every program shared":
        monkeypatch.setattr(numba_source, "SHARE_INSTANCES", 1)
        monkeypatch.setattr(numba_source, "SHARE_LINES", 0)
    else:
        monkeypatch.setattr(numba_source, "CHUNK_LINES", 3)  # a chunk per block program
    with small(1):
        sim = Simulator(diagram(3, mixer=True), base_step=DT, engine="compiled")
        sim.prepare(TICKS)
        loop = sim._runner.loop
        cut = loop.cut
        exported = [n for tick in cut.ticks for g in tick.groups for n in g.exports]
        shapes = {cut.ticks[0].nodes[n].dtype for n in exported if cut.ticks[0].nodes[n].shape}
        assert shapes == {"f", "b"}  # arrays passed on, of floats and of bools
        assert loop.arrays.size >= 3 * TABLE  # the tables, in C
        if packaging == "every program shared":
            assert loop.chunks == 0 and "shift(C, " in loop.source and "shift(F, " in loop.source
        else:
            assert loop.shared_programs == 0
        results = {
            engine: Simulator(diagram(3, mixer=True), base_step=DT, engine=engine).run(
                (TICKS - 1) * DT
            )
            for engine in ("interpreted", "compiled")
        }
        for name in results["interpreted"].signals:
            a, b = (bits(results[e][name]) for e in ("interpreted", "compiled"))
            assert np.array_equal(a, b), name
        assert_twins(results["compiled"], "compiled")

        def build(pick):  # a per-member table: in each member's frame
            d = Diagram("members")
            d.add("feed", Feed(np.arange(ROWS * (N + N * N), dtype=float).reshape(ROWS, -1)))
            d.add("lookup", Lookup1D(pick([[0.0, 2.0, 9.0], [1.0, 3.0, 4.0]]), [0.0, 1.0, -1.0],
                                     width=N))  # fmt: skip
            d.connect("feed.u", "lookup.u")
            d.record("lookup.y")
            return d

        together = Simulator(build(Members), base_step=DT, engine="compiled").run(TICKS * DT)
        for m in range(2):
            alone = Simulator(build(lambda v, m=m: v[m]), base_step=DT, engine="interpreted")
            assert np.array_equal(together["lookup.y"][m], alone.run(TICKS * DT)["lookup.y"])


@pytest.mark.parametrize("size", [1, arrays.SMALL])
@settings(max_examples=4, deadline=None)
@given(seed=SEEDS)
def test_array_ops_equal_the_scalar_code_in_c(size, seed, tmp_path_factory):
    folder = tmp_path_factory.mktemp("c")
    with small(size):
        signals = run_c(diagram(seed), DT, TICKS, folder)
        reference = Simulator(diagram(seed), base_step=DT, engine="interpreted").run(
            (TICKS - 1) * DT
        )
    assert_twins(signals, "C")
    for name in reference.signals:
        assert np.array_equal(bits(signals[name]), bits(reference[name])), name


def test_arrays_traced_as_one_node_each_keep_the_program_small():
    """With every array one node, the array block's program is a fraction of the scalar one's."""
    with small(1):
        trace = trace_plan(Simulator(diagram(1), base_step=DT, engine="interpreted").plan)
    program = trace.programs[0].program
    names = list(diagram(1).blocks)
    count = {name: program.block_of.count(i) for i, name in enumerate(names)}
    assert count["arrays"] < count["scalars"] / 3, count
    ops_used = {n.op for n in program.nodes}
    assert {"matmul", "view", "concat", "sum", "search", "take", "transpose", "any"} <= ops_used


@pytest.mark.parametrize("size", [1, arrays.SMALL])
def test_the_jacobian_of_array_ops_is_the_scalar_codes(size):
    """Differentiated with respect to the feed's state (a state kept as one array)."""
    with small(size):
        sim = Simulator(diagram(3), base_step=DT, engine="interpreted")
        trace = trace_plan(sim.plan)
    tick = trace.programs[0]
    start = sim.initial_state()
    states = [float(c) for s in start.states for c in s]
    held = [float(c) for v in start.values for c in v]
    written = dict(tick.writes)
    layout = Layout.of(sim.plan)

    def nodes(block: str, port: str) -> list[int]:
        ports = [p.name for p in sim.diagram.blocks[block].output_ports]
        return [written[j] for j in layout.output_components(block)[ports.index(port)]]

    wanted = [n for block in ("arrays", "scalars") for port in PORTS for n in nodes(block, port)]
    seeds = Seeds(states=tuple(range(ROWS * (N + N * N))))  # the feed's rows
    ev = differentiate(tick.program, wanted, seeds, t=0.0, states=states, held=held)
    for port in PORTS:
        mine, theirs = nodes("arrays", port), nodes("scalars", port)
        assert np.array_equal(bits([ev.value(n) for n in mine]),
                              bits([ev.value(n) for n in theirs])), port  # fmt: skip
        if port != "pw":  # |u|^1.5 and u mod 0.7: their rules are the scalar ones, kinks aside
            np.testing.assert_allclose(
                ev.jacobian(mine), ev.jacobian(theirs), rtol=1e-13, atol=1e-300, err_msg=port
            )
    # the table lookup's derivative is its segment's slope, d y/d u[0]
    block = sim.diagram.blocks["arrays"]
    i = int(np.searchsorted(block.b[1:], states[0], side="right"))
    assert ev.jacobian(nodes("arrays", "look"))[0, 0] == block.s[i]


class Blowup(Block):
    """A long state (one array) that grows 1e60-fold a hit, and y = 1/(x[0] − c)."""

    array_state = True

    def __init__(self, c: float = 5.0) -> None:
        self.c = c
        super().__init__(outputs={"y": 1}, feedthrough=False)

    def initial_state(self):
        return tuple(1.0 + 0.01 * i for i in range(100))

    def output(self, t, state, inputs):
        x = ops.array(state)
        return (((1.0 / (x[:3] - self.c))[0],),)

    def update(self, t, state, inputs):
        return ops.array(state) * 1e60


@pytest.mark.parametrize(
    ("c", "error", "message"),
    [
        (5.0, NonFiniteError, r"t = 0.05 s \(tick 5\): block 'b' state\[0\] = inf is not finite"),
        (1.0, BlockFailure, r"block 'b' failed in output\(\): ZeroDivisionError"),
    ],
)
def test_a_fault_of_an_array_is_the_interpreted_loops_in_every_engine(c, error, message):
    """A state (one array) that overflows, a division of an array by zero: named alike."""
    rows = {}
    for engine in ("interpreted", "python", "compiled"):
        d = Diagram("faults")
        d.add("b", Blowup(c))
        d.record("b.y")
        with small(1), pytest.raises(error, match=message) as info:
            Simulator(d, base_step=DT, engine=engine).run(1.0)
        rows[engine] = np.asarray(info.value.results["b.y"])
    for engine in ("python", "compiled"):
        assert np.array_equal(bits(rows[engine]), bits(rows["interpreted"])), engine


def test_members_of_array_blocks_are_their_single_runs():
    """Per-member tables, initial delay lines and matrices: a members run (compiled) is each
    member's own run, bit for bit; and the interpreted members run equals it to the ulp."""
    from blocks import Members
    from blocks.library import Gain, Lookup1D, MovingAverage, TransportDelay
    from blocks.library import Sine as SineSource

    rng = np.random.default_rng(11)
    members = 3
    breaks = [np.cumsum(rng.uniform(0.01, 0.2, 100)) - 5.0 for _ in range(members)]
    values = [rng.normal(size=100) for _ in range(members)]
    gains = [rng.normal(size=(2, 2)) for _ in range(members)]

    def build(pick):
        d = Diagram("members of arrays")
        d.add("s", SineSource(3.0, 1.3, 0.2, 0.1, width=2))
        d.add("k", Gain(pick([g.tolist() for g in gains])))
        table = pick([b.tolist() for b in breaks]), pick([v.tolist() for v in values])
        d.add("look", Lookup1D(*table, width=2))
        d.add("delay", TransportDelay(100, initial=pick([0.5, -0.5, 2.0]), width=2))
        d.add("mean", MovingAverage(80, initial=pick([0.1, 0.2, 0.3]), width=2))
        for a, b in [("s.y", "k.u"), ("k.y", "look.u"), ("look.y", "delay.u"), ("k.y", "mean.u")]:
            d.connect(a, b)
        d.record("look.y", "delay.y", "mean.y")
        return d

    duration = 130 * DT
    together = Simulator(build(Members), base_step=DT, engine="compiled").run(duration)
    loose = Simulator(build(Members), base_step=DT, engine="interpreted").run(duration)
    for m in range(members):
        alone = Simulator(build(lambda v, m=m: v[m]), base_step=DT, engine="interpreted").run(
            duration
        )
        for name in alone.signals:
            assert np.array_equal(bits(together[name][m]), bits(alone[name])), (m, name)
            np.testing.assert_allclose(loose[name][m], alone[name], rtol=1e-13, atol=1e-13)


@pytest.mark.slow
def test_a_long_table_in_the_continuous_part_and_its_exact_linearization():
    """A plant fed back through a 2,000-breakpoint table evaluated at the solver's stages: the
    engines agree bit for bit, and the loop's exact Jacobian has the table's segment slope."""
    from blocks.analysis.continuous_linearization import linearize_continuous
    from blocks.library import Gain, Lookup1D, TransferFcn

    b = np.linspace(-3.0, 3.0, 2_000)
    v = np.tanh(2.0 * b)
    d = Diagram("a table in the loop")
    d.add("plant", TransferFcn([1.0], [1.0, 0.5, 2.0], x0=[0.3, 0.0]))
    d.add("table", Lookup1D(b, v))
    d.add("feedback", Gain(-1.5))
    d.connect("plant.y", "table.u")
    d.connect("table.y", "feedback.u")
    d.connect("feedback.y", "plant.u")
    d.record("plant.y", "table.y")
    runs = {e: Simulator(d, base_step=DT, engine=e).run(2.0) for e in ENGINES}
    for engine, result in runs.items():
        assert result.metadata["engine"] == engine
        for name in result.signals:
            assert np.array_equal(bits(result[name]), bits(runs["interpreted"][name])), engine
    exact = linearize_continuous(d, at=1.0, base_step=DT)
    differences = linearize_continuous(d, at=1.0, base_step=DT, exact=False)
    y = float(runs["interpreted"]["plant.y"][100, 0])
    i = int(np.searchsorted(b[1:], y, side="right"))
    slope = (v[i + 1] - v[i]) / (b[i + 1] - b[i])
    # y = x1/1 with x = (x0, x1): the controllable realization of 1/(s² + 0.5 s + 2)
    np.testing.assert_allclose(exact.system.A, differences.system.A, rtol=1e-6)
    assert exact.system.A[0, 1] == pytest.approx(-2.0 - 1.5 * slope, rel=1e-12)
