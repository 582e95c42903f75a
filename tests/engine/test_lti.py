"""LTI blocks simulate exactly what python-control says their discretization does."""

import control
import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.errors import ParameterError
from blocks.library import LTI, Sine, Step, TimeFunction

DT = 0.01
T = np.arange(301) * DT


def run_lti(block: LTI, u_fn, width: int = 1) -> np.ndarray:
    d = Diagram()
    d.add("u", TimeFunction(u_fn, width=width))
    d.add("sys", block)
    d.connect("u.y", f"sys.{block.input_ports[0].name}")
    for port in block.output_ports:
        d.record(f"sys.{port.name}")
    r = Simulator(d, base_step=DT).run(T[-1])
    return np.hstack([r[f"sys.{p.name}"] for p in block.output_ports])


def inputs_of(u_fn, width):
    return np.array([np.atleast_1d(u_fn(t)) for t in T]).reshape(len(T), width).T


@pytest.mark.parametrize("method", ["zoh", "foh", "tustin"])
def test_siso_transfer_function_matches_forced_response_of_sample_system(method):
    sys = control.tf([2.0, 1.0], [1.0, 0.8, 4.0])
    block = LTI(sys, dt=DT, method=method)
    u_fn = lambda t: np.sin(3 * t) + 0.5
    ours = run_lti(block, u_fn)[:, 0]
    sampled = control.sample_system(control.ss(sys), DT, method=method)
    ref = control.forced_response(sampled, T=T, U=inputs_of(u_fn, 1)).outputs
    assert np.max(np.abs(ours - ref)) < 1e-12
    assert np.allclose(block.discrete_system.A, sampled.A)


def test_continuous_step_response_is_exact_at_the_samples_under_zoh():
    # A step is piecewise constant, so ZOH sampling is exact: compare with the continuous solve.
    sys = control.tf([25.0], [1.0, 10.0, 25.0])
    block = LTI(sys, dt=DT)
    ours = run_lti(block, lambda t: 1.0)[:, 0]
    ref = control.step_response(sys, T=T).outputs
    assert np.max(np.abs(ours - ref)) < 1e-10


def test_mimo_state_space_with_named_port_split():
    rng = np.random.default_rng(3)
    A = np.array([[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.5], [0.0, 0.0, -3.0]])
    B = rng.normal(size=(3, 2))
    C = rng.normal(size=(4, 3))
    D = np.zeros((4, 2))
    D[3, 1] = 0.7
    sys = control.ss(A, B, C, D)
    block = LTI(sys, dt=DT, inputs={"u": 2}, outputs={"pos": 3, "acc": 1})
    u_fn = lambda t: (np.cos(t), np.sin(2 * t))
    ours = run_lti(block, u_fn, width=2)
    ref = control.forced_response(
        control.sample_system(sys, DT), T=T, U=inputs_of(u_fn, 2)
    ).outputs.T
    assert np.max(np.abs(ours - ref)) < 1e-12
    assert block.feedthrough_map == {"pos": frozenset(), "acc": frozenset({"u"})}


def test_feedthrough_follows_from_d():
    strictly_proper = LTI(control.tf([1.0], [1.0, 1.0]), dt=DT)
    biproper = LTI(control.tf([1.0, 2.0], [1.0, 1.0]), dt=DT)
    assert not strictly_proper.has_direct_feedthrough
    assert biproper.has_direct_feedthrough


def test_discrete_system_runs_as_given_and_must_match_the_period():
    sys = control.tf([0.5], [1.0, -0.5], DT)
    block = LTI(sys)
    assert block.dt == DT
    ours = run_lti(block, lambda t: 1.0)[:, 0]
    ref = control.forced_response(sys, T=T, U=np.ones_like(T)).outputs
    assert np.max(np.abs(ours - ref)) < 1e-12
    with pytest.raises(ParameterError, match="dt = 0.01, but the block's dt is 0.02"):
        LTI(sys, dt=0.02)


def test_bad_lti_parameters_are_refused_clearly():
    with pytest.raises(ParameterError, match="needs dt"):
        LTI(control.tf([1.0], [1.0, 1.0]))
    with pytest.raises(ParameterError, match="method must be one of"):
        LTI(control.tf([1.0], [1.0, 1.0]), dt=DT, method="euler")
    with pytest.raises(ParameterError, match="StateSpace or TransferFunction"):
        LTI([1, 2, 3], dt=DT)
    with pytest.raises(ParameterError, match="add up to 3, but the system has 2 outputs"):
        LTI(control.ss(-np.eye(2), np.eye(2), np.eye(2), 0), dt=DT, outputs={"a": 1, "b": 2})


def test_initial_state_is_used():
    sys = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])  # an integrator
    block = LTI(sys, dt=DT, x0=[2.0])
    ours = run_lti(block, lambda t: 1.0)[:, 0]
    assert ours[0] == 2.0
    assert ours[-1] == pytest.approx(2.0 + 300 * DT)


def test_blocks_keep_the_python_control_objects_for_analysis():
    sys = control.tf([25.0], [1.0, 10.0, 25.0])
    block = LTI(sys, dt=DT)
    assert block.system is sys
    assert block.continuous_system is sys
    assert block.discrete_system.dt == DT
    z = np.sort_complex(control.poles(block.discrete_system))
    assert np.allclose(z, np.exp(-5 * DT), atol=1e-6)


def test_sine_and_step_sources():
    d = Diagram()
    d.add("s", Sine(amplitude=2.0, frequency=0.5, phase=0.1, bias=1.0, width=2))
    d.add("st", Step(step_time=0.5, initial=0.0, final=[1.0, 2.0], width=2))
    d.record("s.y", "st.y")
    r = Simulator(d, base_step=DT).run(1.0)
    assert np.allclose(r["s.y"][:, 1], 2 * np.sin(np.pi * r.t + 0.1) + 1)
    assert r["st.y"][49].tolist() == [0.0, 0.0]
    assert r["st.y"][50].tolist() == [1.0, 2.0]


def test_mimo_transfer_function_without_slycot_is_realized_channel_by_channel():
    num = [[[1.0], [0.5, 0.0]], [[0.0], [2.0]]]
    den = [[[1.0, 1.0], [1.0, 2.0, 2.0]], [[1.0], [1.0, 3.0]]]
    sys = control.tf(num, den)
    block = LTI(sys, dt=DT, inputs={"u": 2})
    u_fn = lambda t: (np.cos(t), 1.0)
    ours = run_lti(block, u_fn, width=2)
    U = inputs_of(u_fn, 2)
    for i in range(2):
        ref = sum(
            control.forced_response(
                control.sample_system(control.ss(control.tf(num[i][j], den[i][j])), DT),
                T=T,
                U=U[j],
            ).outputs
            for j in range(2)
        )
        assert np.max(np.abs(ours[:, i] - ref)) < 1e-12
