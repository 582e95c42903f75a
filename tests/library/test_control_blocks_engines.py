"""pid, integrator, product and lookup_table in diagrams: every engine gives the same bits.

A loop with all four blocks (and every integration method) runs interpreted, as generated
Python and numba-compiled; a members run equals its single runs; a diagram file with the
four blocks loads and runs.
"""

from __future__ import annotations

import numpy as np
import pytest

from blocks import Diagram, Members, Simulator
from blocks.diagram_file import load_text
from blocks.library import (
    PID,
    Constant,
    DiscreteIntegrator,
    LookupTable,
    Product,
    Sine,
    Step,
    Sum,
)

ENGINES = ("interpreted", "python", "compiled")
METHODS = ("forward_euler", "backward_euler", "trapezoidal")


def control_loop(Kp=4.0, K=2.0, values=(0.0, 0.4, 1.0, 1.2), upper=1.5, width=2) -> Diagram:
    """A PID per method driving an integrator plant through a gain schedule, with resets.

    r (steps and a sine) -> e = r - y -> pid -> u; the plant's input is u times a gain
    looked up from the plant's output (a product and a lookup table), the plant an
    integrator with limits and a reset pulse; each method has its own loop.
    """
    d = Diagram("control blocks")
    lower = Members([-x for x in upper.values]) if isinstance(upper, Members) else -upper
    d.add("r", Sine(0.8, 0.7, 0.3, 0.5, width=width))
    d.add("pulse_on", Step(step_time=0.6, final=1.0))
    d.add("pulse_off", Step(step_time=0.65, final=1.0))
    d.add("pulse", Sum("+-"))
    d.connect("pulse_on.y", "pulse.u1")
    d.connect("pulse_off.y", "pulse.u2")
    for m in METHODS:
        d.add(f"err_{m}", Sum("+-", width=width))
        d.add(
            f"pid_{m}",
            PID(Kp, 3.0, 0.05, 0.03, dt=0.01, lower=lower, upper=upper, method=m, width=width),
        )
        d.add(f"sched_{m}", LookupTable([-1.0, 0.0, 0.5, 1.0], values, width=width))
        d.add(f"lin_{m}", LookupTable([-1.0, 0.0, 1.0], [2.0, 0.0, 1.0], "linear", width=width))
        d.add(f"mul_{m}", Product("**/", width=width))
        d.add(f"bias_{m}", Constant([1.5, 2.0][:width] if width > 1 else 1.5))
        d.add(
            f"plant_{m}",
            DiscreteIntegrator(
                K, dt=0.01, method="forward_euler", lower=-2.0, upper=2.0, reset=True, width=width
            ),
        )
        d.add(f"int_{m}", DiscreteIntegrator(0.5, dt=0.01, method=m, upper=0.3, width=width))
        d.connect("r.y", f"err_{m}.u1")
        d.connect(f"plant_{m}.y", f"err_{m}.u2")
        d.connect(f"err_{m}.y", f"pid_{m}.e")
        d.connect(f"plant_{m}.y", f"sched_{m}.u")
        d.connect(f"pid_{m}.u", f"mul_{m}.u1")
        d.connect(f"sched_{m}.y", f"mul_{m}.u2")
        d.connect(f"bias_{m}.y", f"mul_{m}.u3")
        d.connect(f"mul_{m}.y", f"plant_{m}.u")
        d.connect("pulse.y", f"plant_{m}.reset")
        d.connect(f"err_{m}.y", f"lin_{m}.u")
        d.connect(f"lin_{m}.y", f"int_{m}.u")
        d.record(f"pid_{m}.u", f"plant_{m}.y", f"sched_{m}.y", f"mul_{m}.y", f"int_{m}.y")
        d.record(f"lin_{m}.y")
    return d


def run(diagram: Diagram, engine: str, duration: float = 1.5):
    return Simulator(diagram, engine=engine).run(duration)


def test_every_engine_gives_the_same_bits():
    results = {e: run(control_loop(), e) for e in ENGINES}
    ref = results["interpreted"]
    assert results["compiled"].metadata["engine"] == "compiled"
    assert results["python"].metadata["engine"] == "python"
    for engine, res in results.items():
        assert res.signals.keys() == ref.signals.keys()
        for name in ref.signals:
            assert np.array_equal(res[name], ref[name]), f"{engine}: {name}"
    # The loop does what it is built for: the resets, the limits and the schedule all act.
    plant = ref["plant_forward_euler.y"]
    assert np.all(plant[61:66] == 0.0)  # reset on [0.6, 0.65): the state is 0 the next hit
    assert np.any(np.abs(ref["pid_trapezoidal.u"]) == 1.5)
    assert np.max(ref["int_backward_euler.y"]) == 0.3
    assert len(np.unique(ref["sched_backward_euler.y"])) > 10


def anti_windup_loops() -> Diagram:
    """A PID per anti-windup (and method) on a plant it cannot hold: the limits act long."""
    d = Diagram("anti-windup")
    d.add("r", Sine(1.5, 0.2, 0.0, 0.5, width=2))
    for mode in ("clamping", "back_calculation", "none"):
        for m in METHODS:
            name = f"{mode}_{m}"
            d.add(f"err_{name}", Sum("+-", width=2))
            pid = PID(2.0, 6.0, 0.05, 0.03, dt=0.01, lower=[-1.0, -0.5], upper=[1.0, 0.8],
                      method=m, width=2, anti_windup=mode, Kb=[20.0, 5.0])  # fmt: skip
            d.add(f"pid_{name}", pid)
            d.add(f"plant_{name}", DiscreteIntegrator(0.5, dt=0.01, width=2))
            d.connect("r.y", f"err_{name}.u1")
            d.connect(f"plant_{name}.y", f"err_{name}.u2")
            d.connect(f"err_{name}.y", f"pid_{name}.e")
            d.connect(f"pid_{name}.u", f"plant_{name}.u")
            d.record(f"pid_{name}.u", f"plant_{name}.y")
    return d


def test_every_anti_windup_gives_the_same_bits_in_every_engine():
    results = {e: run(anti_windup_loops(), e, 8.0) for e in ENGINES}
    ref = results["interpreted"]
    for engine, res in results.items():
        for name in ref.signals:
            assert np.array_equal(res[name], ref[name]), f"{engine}: {name}"
    # The three differ once the limits have held a while (the sine asks for more than u gives).
    u = {
        mode: ref[f"pid_{mode}_trapezoidal.u"] for mode in ("clamping", "back_calculation", "none")
    }
    assert np.any(u["clamping"] == 1.0) and np.any(u["none"] == 1.0)
    assert not np.array_equal(u["clamping"], u["none"])
    assert not np.array_equal(u["clamping"], u["back_calculation"])


MEMBERS = {"Kp": [2.0, 4.0, 8.0], "K": [1.0, 2.0, 3.0], "upper": [0.5, 1.5, 3.0]}
TABLES = [(0.0, 0.4, 1.0, 1.2), (1.0, 1.0, 1.0, 1.0), (0.2, 0.1, 2.0, 0.0)]


@pytest.mark.parametrize("engine", ["interpreted", "compiled"])  # python runs members interpreted
def test_a_members_run_equals_the_single_runs(engine):
    batch = run(
        control_loop(
            Kp=Members(MEMBERS["Kp"]),
            K=Members(MEMBERS["K"]),
            values=Members([list(v) for v in TABLES]),
            upper=Members(MEMBERS["upper"]),
        ),
        engine,
    )
    assert batch.members == 3
    assert batch.metadata["engine"] == engine
    for i in range(3):
        single = run(
            control_loop(
                Kp=MEMBERS["Kp"][i], K=MEMBERS["K"][i], values=TABLES[i], upper=MEMBERS["upper"][i]
            ),
            "interpreted",
        )
        for name in single.signals:
            assert np.array_equal(batch[name][i], single[name]), (engine, name, i)


def test_a_single_component_loop_in_every_engine():
    results = {e: run(control_loop(width=1), e, 0.5) for e in ENGINES}
    for name, values in results["interpreted"].signals.items():
        assert values.shape[1] == 1
        for e in ENGINES:
            assert np.array_equal(results[e][name], values), (e, name)


DIAGRAM = """\
base_step: 0.01
duration: 4.0
parameters:
  Kp: 2.0
  Ki: 4.0
blocks:
  r: {type: step, step_time: 0.1, final: 1.0}
  err: {type: sum, signs: "+-"}
  ctrl:
    type: pid
    Kp: Kp
    Ki: Ki
    Kd: 0.02
    Tf: 0.05
    dt: 0.01
    lower: -3
    upper: 3
    method: trapezoidal
  gain:
    type: lookup_table
    breakpoints: [-1, 0, 1, 2]
    values: [0.5, 1, 1.5, 1.5]
    extrapolation: linear
  mul: {type: product, ops: "**"}
  plant:
    type: integrator
    K: 1.0
    dt: 0.01
    lower: -inf
    upper: 5
    reset: false
connections:
  - r.y -> err.u1
  - plant.y -> err.u2
  - err.y -> ctrl.e
  - ctrl.u -> mul.u1
  - plant.y -> gain.u
  - gain.y -> mul.u2
  - mul.y -> plant.u
record: [ctrl.u, plant.y, mul.y]
"""


def test_a_diagram_file_with_the_four_blocks_loads_and_runs():
    loaded = load_text(DIAGRAM, "control.yaml")
    results = {
        e: Simulator(loaded.diagram, base_step=loaded.base_step, engine=e).run(loaded.duration)
        for e in ENGINES
    }
    by_hand = Diagram()
    by_hand.add("r", Step(step_time=0.1, final=1.0))
    by_hand.add("err", Sum("+-"))
    by_hand.add("ctrl", PID(2.0, 4.0, 0.02, 0.05, 0.01, lower=-3, upper=3, method="trapezoidal"))
    by_hand.add("gain", LookupTable([-1, 0, 1, 2], [0.5, 1, 1.5, 1.5], "linear"))
    by_hand.add("mul", Product("**"))
    by_hand.add("plant", DiscreteIntegrator(1.0, 0.01, upper=5))
    for a, b in [
        ("r.y", "err.u1"),
        ("plant.y", "err.u2"),
        ("err.y", "ctrl.e"),
        ("ctrl.u", "mul.u1"),
        ("plant.y", "gain.u"),
        ("gain.y", "mul.u2"),
        ("mul.y", "plant.u"),
    ]:
        by_hand.connect(a, b)
    by_hand.record("ctrl.u", "plant.y", "mul.y")
    expected = Simulator(by_hand, base_step=0.01).run(4.0)
    for e, res in results.items():
        assert res.status == "completed"
        for name in expected.signals:
            assert np.array_equal(res[name], expected[name]), (e, name)
    y = expected["plant.y"][:, 0]
    assert y.max() > 1.2 and abs(y[-1] - 1.0) < 0.01  # it overshoots, then settles


def test_a_diagram_file_refusal_names_the_block_and_parameter():
    from blocks.diagram_file import DiagramFileError

    text = DIAGRAM.replace("method: trapezoidal", "method: tustin")
    with pytest.raises(DiagramFileError, match=r"block 'ctrl': pid: method must be one of"):
        load_text(text, "control.yaml")


def test_the_shipped_multi_rate_example_gives_the_same_bits_in_every_engine():
    """diagrams/pid_lookup.yaml: the PID at 50 ms, the tank at 10 ms."""
    from pathlib import Path

    from blocks.diagram_file import load_diagram

    path = Path(__file__).resolve().parents[2] / "diagrams" / "pid_lookup.yaml"
    loaded = load_diagram(path)
    results = {
        e: Simulator(loaded.diagram, base_step=loaded.base_step, engine=e).run(loaded.duration)
        for e in ENGINES
    }
    ref = results["interpreted"]
    for e, res in results.items():
        for name in ref.signals:
            assert np.array_equal(res[name], ref[name]), (e, name)
    level, opening = ref["tank.y"][:, 0], ref["pid.u"][:, 0]
    assert abs(level[-1] - 1.5) < 0.02  # the level reaches the reference
    assert opening.max() == 1.0 and opening.min() == 0.0  # the valve's limits are met
    # Clamping: once the valve leaves its upper limit, the level never overshoots much.
    assert level.max() < 1.52
