"""A diagram built in Python, saved as YAML and loaded back, is the same diagram."""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest

from blocks.diagram_file import load_diagram, load_text
from blocks.diagram_file.save import diagram_to_yaml, save_diagram
from blocks.engine.diagram import Diagram
from blocks.engine.members import Members
from blocks.engine.simulator import Simulator
from blocks.errors import DiagramError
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
    ZeroOrderHold,
)


def offset_square(t, u):
    """A module-level function: it has an importable name, so it can be saved."""
    return [u[0] ** 2 + 1.0]


def python_diagram() -> Diagram:
    d = Diagram("roundtrip", "built in Python")
    d.add("ref", Step(step_time=0.01, final=[1.0, -0.5], width=2))
    d.add("wave", Sine(amplitude=0.2, frequency=3.0, phase=0.1, width=2))
    d.add("sum", Sum("++-", width=2))
    d.add("bias", Constant([0.05, 0.0], unit="m"))
    d.add("K", Gain([[2.0, 0.1], [0.0, 1.5]]))
    d.add("split", Demux([1, 1]))
    d.add("plant1", LTI(control.tf([1.0], [0.1, 1.0]), dt=0.001))
    d.add("plant2", LTI(control.ss([[-1.0]], [[1.0]], [[2.0]], [[0.0]]), dt=0.002, method="tustin"))
    d.add("join", Mux([1, 1]))
    d.add("limit", Saturation(-2.0, 2.0, width=2))
    d.add("hold", ZeroOrderHold(0.004, width=2))
    d.add("delay", UnitDelay(width=2, initial=[0.0, 0.1], dt=0.002))
    d.add("square", FunctionBlock(offset_square, inputs={"u": 2}, outputs={"y": 1}))
    for a, b in [
        ("ref.y", "sum.u1"), ("wave.y", "sum.u2"), ("delay.y", "sum.u3"), ("sum.y", "K.u"),
        ("K.y", "split.u"), ("split.y1", "plant1.u"), ("split.y2", "plant2.u"),
        ("plant1.y", "join.u1"), ("plant2.y", "join.u2"), ("join.y", "limit.u"),
        ("limit.y", "hold.u"), ("hold.y", "delay.u"), ("bias.y", "square.u"),
    ]:  # fmt: skip
        d.connect(a, b)
    d.record("limit.y", "square.y", "plant1.y")
    return d


def same_value(a, b) -> bool:
    if isinstance(a, (control.TransferFunction, control.StateSpace)):
        sa, sb = control.ss(a), control.ss(b)
        return a.dt == b.dt and all(
            np.allclose(getattr(sa, m), getattr(sb, m), rtol=0, atol=0) for m in "ABCD"
        )
    if isinstance(a, Members):
        return a == b
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same_value(a[k], b[k]) for k in a)
    if callable(a):
        return a is b
    if isinstance(a, (list, tuple)) and any(isinstance(v, str) for v in a):
        return list(a) == list(b)
    if isinstance(a, (list, tuple, np.ndarray)) or isinstance(b, (list, tuple, np.ndarray)):
        return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return a == b


def assert_same_diagram(a: Diagram, b: Diagram) -> None:
    assert a.name == b.name and a.description == b.description
    assert list(a.blocks) == list(b.blocks)
    for name in a.blocks:
        ba, bb = a.blocks[name], b.blocks[name]
        assert type(ba) is type(bb), name
        pa, pb = ba.parameters(), bb.parameters()
        assert pa.keys() == pb.keys(), name
        for key in pa:
            assert same_value(pa[key], pb[key]), (name, key, pa[key], pb[key])
    assert sorted(map(str, a.connections)) == sorted(map(str, b.connections))


def test_saved_diagram_loads_back_the_same(tmp_path):
    d = python_diagram()
    path = save_diagram(d, tmp_path / "d.yaml", base_step=0.001, duration=0.05)
    loaded = load_diagram(path)
    assert_same_diagram(d, loaded.diagram)
    assert loaded.base_step == 0.001 and loaded.duration == 0.05
    # and it simulates identically
    r1 = Simulator(d, base_step=0.001).run(0.05)
    r2 = Simulator(loaded.diagram, base_step=0.001).run(0.05)
    for signal in r1.signals:
        np.testing.assert_array_equal(r1[signal], r2[signal])


def test_saving_twice_gives_the_same_text():
    text = diagram_to_yaml(python_diagram())
    assert diagram_to_yaml(load_text(text).diagram) == text


def test_members_and_discrete_systems_round_trip():
    d = Diagram("m")
    d.add("c", Constant(Members([1.0, 2.0, 3.0])))
    d.add("f", LTI(control.tf([1.0, -0.5], [1.0, -0.9], 0.01)))
    d.connect("c.y", "f.u")
    d.record("f.y")
    assert_same_diagram(d, load_text(diagram_to_yaml(d)).diagram)


@pytest.mark.parametrize("name", ["pid_multirate.yaml", "figure1.yaml"])
def test_shipped_diagrams_round_trip(name):
    loaded = load_diagram(Path(__file__).resolve().parents[2] / "diagrams" / name)
    again = load_text(diagram_to_yaml(loaded.diagram))
    assert_same_diagram(loaded.diagram, again.diagram)


def test_a_lambda_cannot_be_saved():
    d = Diagram("lam")
    d.add("f", FunctionBlock(lambda t: 1.0, feedthrough=False))
    with pytest.raises(DiagramError, match="a lambda or a local function cannot be saved"):
        diagram_to_yaml(d)
