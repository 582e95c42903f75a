"""Sensitivities of a run: against closed forms, against central differences of runs (Figure 1),
the compiled tangent program against the generated Python one, and the mistakes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks import Block, Diagram, Simulator
from blocks.design import DesignError, Sensitivities, SensitivityError, sensitivities
from blocks.design.metrics import metric_gradient
from blocks.design.parameters import with_values
from blocks.diagram_file import load_diagram
from blocks.engine import ops
from blocks.library import Abs, Constant, Gain, MathFunction, Sine, Sum, UnitDelay
from blocks.library.integrator import DiscreteIntegrator
from blocks.sweep.metrics import evaluate_metric, parse_metric

FIGURE1 = Path(__file__).resolve().parents[2] / "diagrams" / "figure1.yaml"


def geometric(g: float = 0.9, x0: float = 2.0) -> Diagram:
    """x[k+1] = g·x[k], x[0] = x0: y_k = x0·g^k."""
    d = Diagram("geometric")
    d.add("delay", UnitDelay(initial=x0, dt=0.1))
    d.add("gain", Gain(K=g))
    d.connect("delay.y", "gain.u")
    d.connect("gain.y", "delay.u")
    d.record("delay.y")
    return d


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_a_geometric_sequence_against_its_closed_form(engine):
    g, x0 = 0.9, 2.0
    sim = Simulator(geometric(g, x0))
    run = sensitivities(sim, ["gain.K", "delay.initial"], 2.0, engine=engine)
    k = np.arange(21.0)
    assert run.metadata["engine"] == engine
    np.testing.assert_array_equal(run["delay.y"][:, 0], run.results["delay.y"][:, 0])
    np.testing.assert_allclose(run["delay.y"][:, 0], x0 * g**k, rtol=1e-14)
    np.testing.assert_allclose(
        run.derivative("delay.y", "gain.K")[:, 0], k * x0 * g ** (k - 1), rtol=1e-13
    )
    np.testing.assert_allclose(run.derivative("delay.y", "delay.initial")[:, 0], g**k, rtol=1e-13)


def test_compiled_and_python_tangent_programs_agree_bit_for_bit_at_every_point():
    diagram = geometric()
    compiled = Sensitivities(diagram, ["gain.K", "delay.initial"], engine="compiled")
    python = Sensitivities(diagram, ["gain.K", "delay.initial"], engine="python")
    for values in ([0.9, 2.0], [1.1, -3.0], [0.5, 0.0]):  # the compiled program is kept
        a, b = compiled.run(1.0, values), python.run(1.0, values)
        np.testing.assert_array_equal(a["delay.y"], b["delay.y"])
        np.testing.assert_array_equal(a.derivatives["delay.y"], b.derivatives["delay.y"])
    assert len(compiled._kept) == 1  # one structure, one program


def test_auto_compiles_the_tangent_program_when_the_study_expects_enough_runs():
    pytest.importorskip("numba", reason="the compiled engine needs numba")
    parameters = ["gain.K", "delay.initial"]
    short = Sensitivities(geometric(), parameters, engine="auto").run(1.0)
    assert short.metadata["engine"] == "python"  # 10 ticks: loading a program costs more
    # 10 ticks in each of 10**8 runs: compiling pays, by the engine's own cost model.
    long = Sensitivities(geometric(), parameters, engine="auto", expected_runs=10**8).run(1.0)
    assert long.metadata["engine"] == "compiled"
    np.testing.assert_array_equal(long.derivatives["delay.y"], short.derivatives["delay.y"])


def test_the_values_are_a_plain_runs_bit_for_bit():
    loaded = load_diagram(FIGURE1, duration=0.5)
    run = Sensitivities(loaded.diagram, ["arm.ke"], engine="python").run(0.5)
    plain = Simulator(loaded.diagram, engine="python").run(0.5)
    assert set(run.results.signals) == set(plain.signals)
    for name in plain.signals:
        np.testing.assert_array_equal(run[name], plain[name])
        assert run.derivative(name).shape == (*plain[name].shape, 1)


# -- Figure 1 against central differences of whole runs ------------------------------------------


@pytest.fixture(scope="module")
def figure1():
    loaded = load_diagram(FIGURE1)
    study = Sensitivities(loaded.diagram, ["arm.ke", "controller.Gamma", "arm.be"], engine="python")
    return study, study.run(loaded.duration), loaded.duration


def richardson(study, j: int, signal: str, duration: float, relative: float = 1e-3) -> np.ndarray:
    """∂signal/∂p_j from four runs: central differences at h and h/2, extrapolated (O(h⁴))."""

    def central(h: float) -> np.ndarray:
        up, down = study.nominal.copy(), study.nominal.copy()
        up[j] += h
        down[j] -= h
        runs = [
            Simulator(with_values(study.diagram, study.parameters, v), engine="python").run(
                duration
            )[signal]
            for v in (up, down)
        ]
        return (runs[0] - runs[1]) / (2 * h)

    h = relative * abs(study.nominal[j])
    return (4 * central(h / 2) - central(h)) / 3


@pytest.mark.parametrize(
    ("parameter", "signal"),
    [("arm.ke", "arm.x"), ("controller.Gamma", "arm.x"), ("arm.be", "arm.F")],
)
def test_figure1_against_central_differences(figure1, parameter, signal):
    study, run, duration = figure1
    j = study.names.index(parameter)
    exact = run.derivative(signal, parameter)
    reference = richardson(study, j, signal, duration)
    scale = np.max(np.abs(reference))
    assert scale > 0  # the wall is touched: the derivatives are not trivially 0
    assert np.max(np.abs(exact - reference)) <= 1e-6 * scale


def test_a_metric_gradient_against_central_differences_of_runs(figure1):
    study, run, duration = figure1
    metric = "rms(xi.y[0]) + ise(xi.y[1])"
    value, gradient = metric_gradient(metric, run)
    expression = parse_metric(metric)

    def measured(values) -> float:
        res = Simulator(with_values(study.diagram, study.parameters, values), engine="python").run(
            duration
        )
        return evaluate_metric(expression, res.signals, res.t, {}, 1)[0]

    assert value == pytest.approx(measured(study.nominal), rel=1e-14)
    for j in range(len(study.parameters)):
        h = 1e-4 * abs(study.nominal[j])
        up, down = study.nominal.copy(), study.nominal.copy()
        up[j] += h
        down[j] -= h
        fd = (measured(up) - measured(down)) / (2 * h)
        assert gradient[j] == pytest.approx(fd, rel=1e-6)


def test_the_gradient_of_a_max_is_the_derivative_at_its_row(figure1):
    _study, run, _duration = figure1
    value, gradient = metric_gradient("max(abs(arm.F[0]))", run)
    force = run["arm.F"][:, 0]
    row = int(np.argmax(np.abs(force)))
    assert value == abs(force[row])
    expected = np.sign(force[row]) * run.derivative("arm.F")[row, 0, :]
    np.testing.assert_allclose(gradient, expected, rtol=1e-6)


# -- what cannot be differentiated, and mistakes ---------------------------------------------------


def test_a_derivative_that_is_not_finite_stops_the_run_naming_the_time():
    """d sqrt(|A sin t|)/dA is infinite at t = 0 (the square root of 0)."""
    d = Diagram()
    d.add("sine", Sine(amplitude=2.0, frequency=1.0))
    d.add("abs", Abs())
    d.add("root", MathFunction("sqrt"))
    d.connect("sine.y", "abs.u")
    d.connect("abs.y", "root.u")
    d.record("root.y")
    for engine in ("python", "compiled"):
        with pytest.raises(SensitivityError, match=r"t = 0 s \(tick 0\).*sine.amplitude") as info:
            sensitivities(Simulator(d, base_step=0.01), ["sine.amplitude"], 0.1, engine=engine)
        assert info.value.time == 0.0
        assert info.value.results.results.status == "failed"


class Branching(Block):
    """y = u if mode > 0 else -u, the branch taken in Python: mode shapes the program."""

    def __init__(self, mode: float = 1.0) -> None:
        self.mode = mode
        super().__init__(inputs={"u": 1}, outputs={"y": 1})

    def output(self, t, state, inputs):
        (u,) = inputs[0]
        return ((u if self.mode > 0 else -u,),)


def test_a_parameter_that_shapes_the_program_is_refused():
    d = Diagram()
    d.add("c", Sine())
    d.add("b", Branching(mode=0.0))  # at 0, the probe above and below take other branches
    d.connect("c.y", "b.u")
    d.record("b.y")
    with pytest.raises(DesignError, match="'b.mode' shapes the program"):
        sensitivities(Simulator(d, base_step=0.1), ["b.mode"], 1.0, engine="python")


def test_mistakes_in_the_parameters_are_named():
    sim = Simulator(geometric())
    with pytest.raises(DesignError, match=r"no block 'gian'; did you mean gain\?"):
        sensitivities(sim, ["gian.K"], 1.0)
    with pytest.raises(DesignError, match=r"has no parameter 'k'; did you mean K\?"):
        sensitivities(sim, ["gain.k"], 1.0)
    with pytest.raises(DesignError, match="is a whole number"):
        sensitivities(sim, ["gain.width"], 1.0)
    with pytest.raises(DesignError, match="is written block.parameter"):
        sensitivities(sim, ["K"], 1.0)
    with pytest.raises(DesignError, match="named twice"):
        sensitivities(sim, ["gain.K", "gain.K"], 1.0)
    with pytest.raises(DesignError, match=r"2 values are needed"):
        Sensitivities(geometric(), ["gain.K", "delay.initial"]).run(1.0, [1.0])


def test_a_vector_parameter_is_differentiated_component_by_component():
    d = Diagram()
    d.add("c", Constant([1.0, 2.0]))
    d.add("s", Sum("++", width=2))
    d.add("delay", UnitDelay(width=2, dt=0.1))
    d.connect("c.y", "s.u1")
    d.connect("delay.y", "s.u2")
    d.connect("s.y", "delay.u")
    d.record("delay.y")
    run = sensitivities(Simulator(d), ["c.value[1]"], 1.0, engine="python")
    k = np.arange(11.0)
    np.testing.assert_array_equal(run.derivative("delay.y", 0)[:, 0], 0.0)
    np.testing.assert_allclose(run.derivative("delay.y", 0)[:, 1], k, rtol=1e-14)


def test_a_block_that_is_not_traced_is_named():
    from blocks.library.callable_block import FunctionBlock

    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("f", FunctionBlock(lambda t, u: (2.0 * u[0],), inputs={"u": 1}, outputs={"y": 1}))
    d.connect("c.y", "f.u")
    d.record("f.y")
    with pytest.raises(DesignError, match="block 'f' cannot be differentiated: it is not traced"):
        sensitivities(Simulator(d, base_step=0.1), ["c.value"], 1.0, engine="python")


def test_continuous_blocks_are_refused_for_now():
    d = Diagram()
    d.add("c", Constant(1.0))
    d.add("i", DiscreteIntegrator(method="continuous"))
    d.connect("c.y", "i.u")
    d.record("i.y")
    with pytest.raises(DesignError, match="continuous blocks are not computed yet"):
        sensitivities(Simulator(d, base_step=0.1), ["c.value"], 1.0)


class Squared(Block):
    """y = (k u)² written with ops, to check a user block differentiates as the library's."""

    def __init__(self, k: float = 2.0) -> None:
        self.k = k
        super().__init__(inputs={"u": 1}, outputs={"y": 1})

    def output(self, t, state, inputs):
        (u,) = inputs[0]
        return ((ops.where(u > 0.0, (self.k * u) ** 2, 0.0),),)


def test_a_user_block_written_with_ops_differentiates_as_its_formula():
    d = Diagram()
    d.add("sine", Sine(frequency=0.5))
    d.add("sq", Squared(k=2.0))
    d.connect("sine.y", "sq.u")
    d.record("sine.y", "sq.y")
    run = sensitivities(Simulator(d, base_step=0.01), ["sq.k"], 2.0, engine="python")
    u = run["sine.y"][:, 0]
    expected = np.where(u > 0, 2 * 2.0 * u**2, 0.0)
    np.testing.assert_allclose(run.derivative("sq.y", "sq.k")[:, 0], expected, rtol=1e-14, atol=0)
