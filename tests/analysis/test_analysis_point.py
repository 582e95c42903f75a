"""Loop transfers and signal-to-signal transfers against the hand-derived loop."""

from __future__ import annotations

import cmath

import numpy as np
import pytest

from blocks.analysis import linearize_loop
from blocks.analysis.analysis_point import (
    closed_loop_matrix,
    loop_transfer,
    run_window,
    signal_transfer,
)
from blocks.analysis.state_vector import copy_state
from blocks.engine import Simulator
from blocks.errors import DiagramError

from .test_linearize import KP, T, loop, plant_coefficients


def evaluate(system, z: complex) -> np.ndarray:
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    return C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D


def test_run_window_reproduces_the_simulator():
    sim = Simulator(loop(controller_dt=2 * T))
    state = sim.initial_state()
    sim.advance(state, 13)
    ours, theirs = copy_state(state), copy_state(state)
    run_window(sim, ours, 40)
    sim.advance(theirs, 40)
    assert ours.states == theirs.states and ours.values == theirs.values and ours.k == 40


def test_loop_transfer_at_the_controller_output():
    # Broken at kp.y: u -> delay -> plant -> e = r - x -> Kp: G(z) = -Kp b / (z (z - a)),
    # so L(z) = Kp b / (z (z - a)).
    a, b = plant_coefficients(T)
    L = loop_transfer(loop(), "kp.y", at=0.2)
    assert L.dt == pytest.approx(T)
    for w in (0.5, 5.0, 50.0):
        z = cmath.exp(1j * w * T)
        expected = KP * b / (z * (z - a))
        assert evaluate(L, z)[0, 0] == pytest.approx(expected, rel=1e-7)


def test_closing_the_broken_loop_gives_the_closed_loop_poles():
    d = loop()
    L = loop_transfer(d, "kp.y", at=0.2)
    G = -1.0 * L  # the open loop u -> y
    closed = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(G)))
    np.testing.assert_allclose(
        closed, np.sort_complex(linearize_loop(d, at=0.2).poles()), atol=1e-9
    )


def test_signal_transfer_from_reference_to_plant_output():
    # Disturbance added to r.y, read at plant.y at the window's first tick: y = x has no
    # direct path, T(z) = Kp b / (z (z - a) + Kp b).
    a, b = plant_coefficients(T)
    tf = signal_transfer(loop(), "r.y", "plant.y", at=0.1)
    for w in (1.0, 30.0):
        z = cmath.exp(1j * w * T)
        assert evaluate(tf, z)[0, 0] == pytest.approx(KP * b / (z * (z - a) + KP * b), rel=1e-7)


def test_unknown_signal_is_refused():
    with pytest.raises(DiagramError, match="not a signal"):
        loop_transfer(loop(), "kp", at=0.1)
    with pytest.raises(DiagramError, match="no block"):
        loop_transfer(loop(), "nothere.y", at=0.1)
    with pytest.raises(DiagramError, match="width 1"):
        loop_transfer(loop(), "kp.y[3]", at=0.1)


def test_crossings_agree_with_python_control_on_a_plain_loop():
    import control

    from blocks.analysis.loop_report import crossings

    L = loop_transfer(loop(kp=2.0), "kp.y", at=0.2)
    found = crossings(L)
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(L)
    assert found.unstable_open_loop == 0
    assert len(found.gain_crossovers) == 1 and len(found.phase_crossovers) == 1
    assert found.gain_crossovers[0][0] == pytest.approx(w_gc, rel=1e-3)
    assert found.gain_crossovers[0][1] == pytest.approx(pm, abs=0.05)
    assert found.phase_crossovers[0][0] == pytest.approx(w_pc, rel=1e-3)
    assert found.phase_crossovers[0][1] == pytest.approx(20 * np.log10(gm), abs=0.01)
