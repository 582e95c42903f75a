"""The hybrid loop: a discrete controller around a continuous plant, the solver between ticks.

The finite-difference map over one hyperperiod must be the zero-order-hold
sampled loop: its poles are those of python-control's
``feedback(C, sample_system(P, dt, 'zoh'))``, and the loop broken at the
controller's output is C(z)·P_zoh(z).
"""

from __future__ import annotations

import cmath

import control
import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.analysis.analysis_point import loop_transfer, run_window
from blocks.analysis.linearize import linearize_loop
from blocks.analysis.loop_kind import loop_kind
from blocks.analysis.state_vector import copy_state
from blocks.engine.continuous import SolverOptions
from blocks.errors import DiagramError
from blocks.library import LTI, Constant, Sum
from tests.engine.continuous_blocks import StateSpace2


def plant(w: float, z: float) -> control.StateSpace:
    return control.ss([[0.0, 1.0], [-w * w, -2 * z * w]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])


def hybrid(controller: control.TransferFunction, w: float, z: float) -> Diagram:
    d = Diagram("hybrid")
    d.add("r", Constant(1.0))
    d.add("e", Sum("+-"))
    d.add("k", LTI(controller, dt=controller.dt))
    d.add("plant", StateSpace2(w, z))
    d.connect("r.y", "e.u1")
    d.connect("plant.y", "e.u2")
    d.connect("e.y", "k.u")
    d.connect("k.y", "plant.u")
    return d


CASES = {
    # a PI-like controller at 50 ms, the plant integrated over five ticks of 10 ms
    "five ticks a sample": (control.tf([0.8, 0.5], [1, -1], 0.05), 2.0, 0.3, 0.01, None),
    # a fast plant, several solver steps a tick: the step size must not carry over
    "fast plant, dop853": (
        control.tf([5.0, -4.0], [1, -1], 0.1), 20.0, 0.3, 0.1,
        SolverOptions("dop853", rtol=1e-8, atol=1e-10),
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", CASES)
def test_hybrid_poles_are_those_of_the_zoh_sampled_loop(case):
    C, w, z, base_step, solver = CASES[case]
    sim = Simulator(hybrid(C, w, z), base_step=base_step, solver=solver)
    assert loop_kind(sim).kind == "hybrid"
    lin = linearize_loop(sim, at=1.0)
    assert lin.dt == pytest.approx(C.dt)
    assert lin.names == ["k.state[0]", "plant.state[0]", "plant.state[1]"]
    expected = control.poles(control.feedback(C, control.sample_system(plant(w, z), C.dt, "zoh")))
    got = np.sort_complex(lin.poles())
    np.testing.assert_allclose(got, np.sort_complex(expected), atol=1e-6)
    assert lin.nonsmooth == []


def test_the_hybrid_loop_broken_at_the_controller_is_c_times_the_sampled_plant():
    C, w, z, base_step, solver = CASES["five ticks a sample"]
    sim = Simulator(hybrid(C, w, z), base_step=base_step, solver=solver)
    L = loop_transfer(sim, "k.y", at=1.0)
    assert L.dt == pytest.approx(C.dt)
    expected = C * control.sample_system(plant(w, z), C.dt, "zoh")
    for omega in (0.1, 1.0, 5.0, 30.0):
        zk = cmath.exp(1j * omega * C.dt)
        A, B, Cm, D = (np.asarray(m) for m in (L.A, L.B, L.C, L.D))
        ours = (Cm @ np.linalg.solve(zk * np.eye(A.shape[0]) - A, B) + D)[0, 0]
        assert ours == pytest.approx(complex(control.evalfr(expected, zk)), rel=1e-6)


def test_a_signal_the_solver_recomputes_is_no_analysis_point_of_a_hybrid_loop():
    C, w, z, base_step, _ = CASES["five ticks a sample"]
    sim = Simulator(hybrid(C, w, z), base_step=base_step)
    with pytest.raises(DiagramError, match="recomputed between ticks"):
        loop_transfer(sim, "plant.y", at=1.0)


def test_run_window_integrates_like_the_simulator():
    C, w, z, base_step, _ = CASES["five ticks a sample"]
    sim = Simulator(hybrid(C, w, z), base_step=base_step, engine="interpreted")
    state = sim.initial_state()
    sim.advance(state, 13)
    ours, theirs = copy_state(state), copy_state(state)
    sim.reset_solver()
    run_window(sim, ours, 40)
    sim.reset_solver()
    sim.advance(theirs, 40)
    assert ours.states == theirs.states and ours.values == theirs.values and ours.k == 40
