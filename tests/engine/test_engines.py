"""The engines agree: interpreted, generated Python and numba-compiled runs of every block.

Each library block is written once (``output``/``update`` with :mod:`blocks.engine.ops`);
the traced programs must compute exactly what the interpreted loop computes, for single
runs, members and multi-rate diagrams, with the same faults. Compiled programs go to the
cache folder of this test session (tests/conftest.py).
"""

from __future__ import annotations

import math
from collections import Counter

import control
import numpy as np
import pytest

from blocks import Block, Diagram, Members, Simulator
from blocks.diagram_file import load_diagram
from blocks.engine import ops
from blocks.engine.engines import EngineError
from blocks.engine.members import coefficient, count_members
from blocks.errors import BlockFailure, NonFiniteError
from blocks.library import (
    LTI,
    Constant,
    Demux,
    FunctionBlock,
    Gain,
    Mux,
    Saturation,
    Sine,
    Step,
    Sum,
    UnitDelay,
)
from blocks.library.adaptive_controller import AdaptiveImpedanceController
from blocks.library.arm.two_link_arm import TwoLinkArm
from blocks.library.hold import ZeroOrderHold
from blocks.library.impedance_filter import ImpedanceFilter
from blocks.library.lambda_filter import LambdaFilter
from blocks.library.trajectory import Trajectory

from .helpers import growing

ENGINES = ("interpreted", "python", "compiled")


class Scale(Block):
    """y = k·tanh(u): a new block written once, as docs/engine.md shows."""

    def __init__(self, k: float | Members = 2.0, width: int = 1) -> None:
        self.k, self.width = k, width
        self._k = coefficient(k)  # a float, or an array with one value per member
        super().__init__(inputs={"u": width}, outputs={"y": width})

    @property
    def members(self) -> int | None:
        return count_members(self.k)

    def output(self, t, state, inputs):
        return (tuple(self._k * ops.tanh(u) for u in inputs[0]),)


def _signal(d: Diagram, name: str, width: int, rng: np.random.Generator) -> str:
    """A time-varying signal of ``width`` distinct components: sines mixed by a gain."""
    d.add(f"{name}_wave", Sine(float(rng.uniform(0.2, 1.0)), float(rng.uniform(0.3, 2)), 0.3,
                               float(rng.normal()), width=width))  # fmt: skip
    mix = np.eye(width) + 0.3 * rng.normal(size=(width, width))
    d.add(f"{name}_mix", Gain(mix.tolist()))
    d.connect(f"{name}_wave.y", f"{name}_mix.u")
    return f"{name}_mix.y"


def every_block(seed: int = 1) -> Diagram:
    """One diagram with every library block that traces, each fed time-varying inputs."""
    rng = np.random.default_rng(seed)
    d = Diagram("every block")
    blocks = {
        "constant": Constant([0.5, -1.5]),
        "step": Step(step_time=0.05, initial=[0.0, 1.0], final=[2.0, -1.0], width=2),
        "sine": Sine(0.7, 0.4, 0.1, 0.2, width=2),
        "gain_scalar": Gain(2.5, width=3),
        "gain_matrix": Gain([[1.0, -2.0, 0.5], [0.0, 3.0, 1.0]]),
        "sum": Sum("+-+", width=2),
        "saturation": Saturation(-0.4, [0.3, 0.8], width=2),
        "delay": UnitDelay(width=2, initial=[0.1, 0.2]),
        "hold": ZeroOrderHold(dt=0.02, width=2),
        "mux": Mux([1, 2]),
        "demux": Demux([2, 1]),
        "lti": LTI(control.tf([1.0, 0.5], [1.0, 1.2, 4.0]), dt=0.01),
        "lti_tustin": LTI(
            control.ss([[-1.0, 2.0], [-2.0, -0.5]], [[1.0], [0.0]], [[1.0, 1.0]], [[0.3]]),
            dt=0.01,
            method="tustin",
        ),
        "impedance": ImpedanceFilter(M=1.0, B=10.0, K=25.0, dt=0.01),
        "lambda": LambdaFilter(Kp=30.0, Kv=15.0, lam=10.0, dt=0.01),
        "trajectory": Trajectory(
            xd=["0.5 + 0.1*sin(pi*t)*exp(-t) if t > 0.1 else 0.2", "max(t, 0.3)**2 / (1 + t)"],
            dt=0.01,
        ),
        "arm": TwoLinkArm(dt=0.01),
        "controller": AdaptiveImpedanceController(dt=0.01),
        "scale": Scale(1.5, width=2),
    }
    for name, block in blocks.items():
        d.add(name, block)
        for port in block.input_ports:
            if name == "controller" and port.name in ("q", "qd"):
                continue
            d.connect(_signal(d, f"{name}_{port.name}", port.width, rng), f"{name}.{port.name}")
    d.connect("arm.q", "controller.q")
    d.connect("arm.qd", "controller.qd")
    d.record(*(f"{n}.{p.name}" for n, b in blocks.items() for p in b.output_ports))
    return d


def _runs(make, duration, **options):
    return {engine: Simulator(make(), engine=engine, **options).run(duration) for engine in ENGINES}


def _assert_same(results):
    """The same bits in every engine: compared as integers, so that a sign of zero counts."""
    ref = results["interpreted"]
    for engine, res in results.items():
        assert res.signals.keys() == ref.signals.keys()
        for name in ref.signals:
            same = np.array_equal(res[name].view(np.int64), ref[name].view(np.int64))
            assert same, f"{engine}: {name}"
        assert np.array_equal(res.t, ref.t)


def test_every_block_traced_python_and_compiled_equal_the_interpreted_run():
    results = _runs(every_block, 0.5, base_step=0.01)
    _assert_same(results)
    assert results["compiled"].metadata["engine"] == "compiled"
    assert results["python"].metadata["engine"] == "python"


def test_members_compiled_equal_members_interpreted_and_single_runs():
    ke = [500.0, 1000.0, 2000.0, 4000.0]

    def arm_loop(ke_value):
        d = Diagram("members")
        d.add("arm", TwoLinkArm(ke=ke_value, x1e=0.5, dt=0.01))
        d.add("push", Constant([3.0, 0.0]))
        d.add("ctrl", Gain(Members([[1.0, 0.5, 0.2, 0.1]]) if False else 1.0, width=2))
        d.connect("push.y", "ctrl.u")
        d.connect("ctrl.y", "arm.Fa")
        d.record("arm.x", "arm.F")
        return d

    members = {
        e: Simulator(arm_loop(Members(ke)), engine=e).run(0.5) for e in ("interpreted", "compiled")
    }
    for name in members["interpreted"].signals:
        assert np.array_equal(members["compiled"][name], members["interpreted"][name]), name
    for i, value in enumerate(ke):
        single = Simulator(arm_loop(value), engine="compiled").run(0.5)
        for name in single.signals:
            assert np.array_equal(members["compiled"][name][i], single[name]), (name, i)


def test_multi_rate_compiled_equals_interpreted():
    loaded = load_diagram("diagrams/pid_multirate.yaml")
    results = {
        e: Simulator(loaded.diagram, base_step=loaded.base_step, engine=e).run(2.0) for e in ENGINES
    }
    _assert_same(results)


def test_a_block_that_cannot_be_traced_keeps_a_run_from_compiling_and_says_which():
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("f", FunctionBlock(lambda t, u: u[0] * 2.0, inputs={"u": 1}))
    d.connect("c.y", "f.u")
    d.record("f.y")
    with pytest.raises(EngineError, match="block 'f' cannot be traced"):
        Simulator(d, base_step=0.1, engine="compiled").prepare(10)
    long = Simulator(d, base_step=0.1).prepare(10**8)  # auto, a run long enough to compile
    assert long.name == "python"
    assert long.note.startswith("not compiled: block 'f' cannot be traced: FunctionBlock")
    assert long.metadata()["engine_note"] == long.note
    short = Simulator(d, base_step=0.1).run(1.0)  # compiling would not pay: nothing to say
    assert short.metadata["engine"] == "python" and "engine_note" not in short.metadata


def test_a_non_finite_value_stops_every_engine_alike():
    errors = {}
    for engine in ENGINES:
        with pytest.raises(NonFiniteError) as info:
            Simulator(growing(), base_step=0.01, engine=engine).run(100.0)
        errors[engine] = info.value
    ref = errors["interpreted"]
    for engine, error in errors.items():
        assert str(error) == str(ref), engine
        assert np.array_equal(error.results["z.y"], ref.results["z.y"]), engine


def test_a_singular_arm_stops_the_compiled_run_with_the_arm_s_own_error():
    def pushed():
        d = Diagram("singular")
        d.add("arm", TwoLinkArm(wall=False, dt=0.01))
        d.add("push", Constant([60.0, 0.0]))
        d.connect("push.y", "arm.Fa")
        d.record("arm.x")
        return d

    errors = {}
    for engine in ENGINES:
        with pytest.raises(BlockFailure) as info:
            Simulator(pushed(), engine=engine).run(5.0)
        errors[engine] = info.value
    for error in errors.values():
        assert "singular configuration" in str(error)
        assert str(error) == str(errors["interpreted"])
        assert len(error.results.t) == len(errors["interpreted"].results.t)


def test_a_division_by_zero_is_an_error_in_every_engine():
    class Reciprocal(Block):
        def __init__(self):
            super().__init__(inputs={"u": 1}, outputs={"y": 1})

        def output(self, t, state, inputs):
            return ((1.0 / inputs[0][0],),)

    def loop():
        d = Diagram()
        d.add("ramp", Sine(1.0, 1.0, -math.pi / 2, 1.0))  # 1 - cos: zero at t = 0
        d.add("inv", Reciprocal())
        d.connect("ramp.y", "inv.u")
        d.record("inv.y")
        return d

    for engine in ENGINES:
        with pytest.raises(BlockFailure, match="block 'inv' failed in output"):
            Simulator(loop(), base_step=0.1, engine=engine).run(1.0)


def test_a_block_written_once_runs_interpreted_as_members_and_compiled():
    def loop(k):
        d = Diagram("scale")
        d.add("s", Sine(2.0, 1.0))
        d.add("y", Scale(k))
        d.connect("s.y", "y.u")
        d.record("y.y")
        return d

    sim = Simulator(loop(1.5), base_step=0.01, engine="compiled")
    assert sim.engine.name == "compiled"
    compiled = sim.run(0.5)["y.y"][:, 0]
    t = np.arange(51) * 0.01
    np.testing.assert_allclose(compiled, 1.5 * np.tanh(2.0 * np.sin(2 * np.pi * t)), rtol=1e-14)
    members = Simulator(loop(Members([1.0, 2.0])), base_step=0.01).run(0.5)["y.y"]
    np.testing.assert_allclose(members[1, :, 0], 2.0 * np.tanh(2.0 * np.sin(2 * np.pi * t)))


def test_generated_sources_hold_only_our_names_and_numbers():
    for engine in ("python", "compiled"):
        source = Simulator(every_block(), base_step=0.01, engine=engine).generated_source
        assert "every block" not in source and "trajectory" not in source
        assert "sin(pi" not in source  # expressions arrive as traced trees, not as text
        for word in ("eval", "exec", "open(", "__import__"):
            assert word not in source


def test_a_member_that_diverges_stops_the_members_run_alike_in_every_engine():
    def loop():
        d = Diagram("diverging member")
        d.add("z", UnitDelay(initial=1.0, dt=0.01))
        d.add("g", Gain(Members([0.5, 1.0, 1e30, 2.0])))
        d.connect("z.y", "g.u")
        d.connect("g.y", "z.u")
        d.record("z.y")
        return d

    errors = {}
    for engine in ("interpreted", "compiled"):
        with pytest.raises(NonFiniteError) as info:
            Simulator(loop(), engine=engine).run(1.0)
        errors[engine] = info.value
    assert "member 2" in str(errors["interpreted"])
    assert str(errors["compiled"]) == str(errors["interpreted"])
    a, b = (errors[e].results["z.y"] for e in ("compiled", "interpreted"))
    assert a.shape == b.shape and np.array_equal(a, b)


# ---- how the compiled engine packages a diagram (blocks/engine/trace/numba_source.py) -----------


class Through(Block):
    """y = u, declared without feedthrough: it passes on the value its driver held."""

    def __init__(self) -> None:
        super().__init__(inputs={"u": 1}, outputs={"y": 1}, feedthrough=False)

    def output(self, t, state, inputs):
        return inputs


def chain_of_gains(n: int, gain: float | Members = 1.0001) -> Diagram:
    d = Diagram("chain")
    d.add("src", Sine(1.0))
    previous = "src.y"
    for i in range(n):
        d.add(f"g{i}", Gain(gain))
        d.connect(previous, f"g{i}.u")
        previous = f"g{i}.y"
    d.record(previous)
    return d


def packaging_cases(gain: float | Members = 1.5) -> Diagram:
    """Every case of the packaging, in few blocks.

    s1 and s2 share sin(2 pi t) (a value that is not an output, read by a later block
    from the scratch part); g1 and g2 compute one node (the second's output is the
    first's); ``lie`` passes on z's value of the last tick, which z overwrites before
    ``sum`` reads it (a snapshot); the hold at 30 ms makes two tick programs.
    """
    d = Diagram("packaging")
    d.add("s1", Sine(2.0, 1.0))
    d.add("s2", Sine(3.0, 1.0))
    d.add("g1", Gain(gain))
    d.add("g2", Gain(gain))
    d.add("lie", Through())
    d.add("z", UnitDelay(initial=0.25))
    d.add("sum", Sum("++-"))
    d.add("hold", ZeroOrderHold(dt=0.03))
    d.add("sat", Saturation(-1.0, 1.0))
    for a, b in [("s1.y", "g1.u"), ("s1.y", "g2.u"), ("z.y", "lie.u"), ("g1.y", "z.u"),
                 ("lie.y", "sum.u1"), ("z.y", "sum.u2"), ("s2.y", "sum.u3"),
                 ("sum.y", "hold.u"), ("g2.y", "sat.u")]:  # fmt: skip
        d.connect(a, b)
    d.record("g1.y", "g2.y", "z.y", "lie.y", "sum.y", "hold.y", "sat.y", "s2.y")
    return d


def compiled_functions(build) -> Counter:
    """How many times numba compiled each function (by name) while ``build()`` ran."""
    from numba.core import event

    counts: Counter = Counter()

    class Count(event.Listener):
        def on_start(self, ev):
            counts[ev.data["dispatcher"].py_func.__name__] += 1

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", Count()):
        build()
    return counts


def test_a_chain_of_gains_compiles_one_gain_and_a_longer_chain_loads_it(tmp_path, monkeypatch):
    monkeypatch.setenv("BLOCKS_CACHE_DIR", str(tmp_path / "cache"))
    sims = {}

    def build(n):
        sims[n] = Simulator(chain_of_gains(n), base_step=0.01, engine="compiled")
        sims[n].prepare(100)

    first = compiled_functions(lambda: build(12))
    assert first["block"] == 1  # the gain, for all twelve
    assert first["chunk_0"] == 1 and first["tick_loop"] == 1  # the sine; the driver
    assert sims[12]._runner.loop.shared_programs == 1
    second = compiled_functions(lambda: build(40))  # another diagram: its own driver
    assert second["block"] == 0 and sims[40]._runner.loop.compiled_programs == 0
    assert second["tick_loop"] == 1
    for n, sim in sims.items():
        interpreted = Simulator(chain_of_gains(n), base_step=0.01, engine="interpreted")
        _assert_same({"compiled": sim.run(0.5), "interpreted": interpreted.run(0.5)})


def test_no_generated_function_grows_with_the_chain():
    from blocks.engine.trace.diagram_trace import trace_plan
    from blocks.engine.trace.numba_source import _sources, compile_work

    def lines(n):
        sources = _sources(trace_plan(Simulator(chain_of_gains(n), base_step=0.01).plan))
        return [len(text.splitlines()) for text in (*sources.blocks, sources.driver)]

    assert lines(12) == lines(300)
    # and auto's estimate of the compile (what numba compiles) does not grow either
    work = [compile_work(trace_plan(Simulator(chain_of_gains(n), base_step=0.01).plan))
            for n in (12, 300)]  # fmt: skip
    assert work[0] == work[1] and work[0][1] == 1  # one gain program


@pytest.mark.parametrize("packaging", ["every program shared", "every program inline"])
def test_every_packaging_computes_the_interpreted_bits(packaging, monkeypatch):
    from blocks.engine.trace import numba_source

    monkeypatch.setattr(numba_source, "FAN_OUT", 2)  # a tree of pick functions
    if packaging == "every program shared":
        monkeypatch.setattr(numba_source, "SHARE_INSTANCES", 1)
        monkeypatch.setattr(numba_source, "SHARE_LINES", 0)
    else:
        monkeypatch.setattr(numba_source, "CHUNK_LINES", 3)  # a chunk per block program
    sim = Simulator(packaging_cases(), base_step=0.01, engine="compiled")
    sim.prepare(50)
    loop = sim._runner.loop
    cut = loop.cut
    assert any(tick.snapshot_list for tick in cut.ticks)
    assert any(g.exports for tick in cut.ticks for g in tick.groups)
    assert len(cut.ticks) == 2  # ticks with and without the hold
    if packaging == "every program shared":
        assert loop.shared_programs > 4 and loop.chunks == 0
    else:
        assert loop.shared_programs == 0 and loop.chunks > 4
    assert "def pick_" in loop.source
    results = {"compiled": sim.run(0.5)}
    results["interpreted"] = Simulator(packaging_cases(), base_step=0.01, engine="interpreted").run(
        0.5
    )
    _assert_same(results)
    # Members are independent runs of the same functions, their values in the frame.
    members = Simulator(packaging_cases(Members([0.5, 1.5, -2.0])), base_step=0.01).run(0.5)
    for i, value in enumerate([0.5, 1.5, -2.0]):
        single = Simulator(packaging_cases(value), base_step=0.01, engine="compiled").run(0.5)
        for name in single.signals:
            assert np.array_equal(members[name][i], single[name]), (name, i)


def test_a_fault_in_a_shared_block_program_stops_the_run_at_its_tick(monkeypatch):
    from blocks.engine.trace import numba_source

    monkeypatch.setattr(numba_source, "SHARE_INSTANCES", 1)
    monkeypatch.setattr(numba_source, "SHARE_LINES", 0)
    errors = {}
    for engine in ("interpreted", "compiled"):
        with pytest.raises(NonFiniteError) as info:
            Simulator(growing(), base_step=0.01, engine=engine).run(100.0)
        errors[engine] = info.value
    assert str(errors["compiled"]) == str(errors["interpreted"])
    a, b = (errors[e].results["z.y"] for e in ("compiled", "interpreted"))
    assert np.array_equal(a, b)


def test_a_simulator_fingerprints_its_diagram_once(monkeypatch):
    calls = []
    original = Diagram.fingerprint

    def counted(self):
        calls.append(self)
        return original(self)

    monkeypatch.setattr(Diagram, "fingerprint", counted)
    sim = Simulator(chain_of_gains(3), base_step=0.01, engine="interpreted")
    runs = [sim.run(0.05) for _ in range(3)]
    assert len(calls) == 1
    assert {r.metadata["diagram_sha256"] for r in runs} == {original(sim.diagram)}
