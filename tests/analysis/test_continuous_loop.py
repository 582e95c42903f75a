"""The continuous closed loop: A = df/dy of the traced right-hand side, against hand math.

A second-order plant (tests/engine/continuous_blocks.py StateSpace2) under a
continuous proportional controller built from Gain and Sum has the closed loop
ẋ = v, v̇ = −(w² + Kp) x − 2 z w v + Kp r, written here by hand and by
python-control's ``feedback``; a pendulum checks a nonlinear loop.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.analysis.continuous_io import (
    continuous_component_loops,
    continuous_loop_transfer,
    continuous_signal_transfer,
)
from blocks.analysis.continuous_linearization import linearize_continuous
from blocks.analysis.linearize import linearize_loop, run_state_at
from blocks.analysis.loop_kind import loop_kind
from blocks.analysis.loop_report import crossings, frequency_response
from blocks.errors import DiagramError
from blocks.library import Constant, FunctionBlock, Gain, Sine, Sum
from tests.engine.continuous_blocks import Decay, StateSpace2
from tests.engine.test_jacobian import Pendulum, pendulum_loop

W, Z, KP = 2.0, 0.3, 3.0
PLANT = control.ss([[0.0, 1.0], [-W * W, -2 * Z * W]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])


def p_loop(kp: float = KP, reference=None, middle=None) -> Diagram:
    """r -> e = r - y -> Kp -> plant -> y, every block continuous or stateless."""
    d = Diagram("p_loop")
    d.add("r", reference if reference is not None else Constant(1.0))
    d.add("e", Sum("+-"))
    d.add("k", Gain(kp))
    d.add("plant", StateSpace2(W, Z))
    d.connect("r.y", "e.u1")
    d.connect("plant.y", "e.u2")
    if middle is None:
        d.connect("e.y", "k.u")
    else:
        d.add("m", middle)
        d.connect("e.y", "m.u")
        d.connect("m.y", "k.u")
    d.connect("k.y", "plant.u")
    d.record("plant.y")
    return d


def at(d: Diagram, t: float = 1.3):
    return run_state_at(Simulator(d, base_step=0.01), at=t)


def test_the_closed_loop_a_is_the_hand_written_one_exactly():
    lin = linearize_continuous(p_loop(), at=1.3, base_step=0.01)
    hand = np.array([[0.0, 1.0], [-(W * W + KP), -2 * Z * W]])
    assert lin.method == "exact" and lin.note is None
    assert np.max(np.abs(lin.A - hand)) <= 1e-12
    assert lin.names == ["plant.state[0]", "plant.state[1]"]
    assert lin.system.dt == 0 and control.isctime(lin.system, strict=True)
    expected = np.sort_complex(control.poles(control.feedback(KP * PLANT, 1)))
    np.testing.assert_allclose(np.sort_complex(lin.poles()), expected, atol=1e-12)
    assert lin.unstable() == []
    assert "exact Jacobian of the traced right-hand side" in lin.table()
    data = lin.to_json()
    assert data["kind"] == "continuous" and data["method"] == "exact" and data["dt"] == 0.0


def test_a_time_varying_reference_enters_affinely_and_does_not_change_a():
    d = p_loop(reference=Sine(amplitude=2.0, frequency=0.7))
    lin = linearize_continuous(d, at=0.77, base_step=0.01)
    hand = np.array([[0.0, 1.0], [-(W * W + KP), -2 * Z * W]])
    assert np.max(np.abs(lin.A - hand)) <= 1e-12


def test_an_unstable_gain_gives_poles_in_the_right_half_plane():
    # Kp = -10 < -w²: s² + 2 z w s + (w² + Kp) has one positive real root
    lin = linearize_continuous(p_loop(kp=-10.0), at=0.0, base_step=0.01)
    hand = np.roots([1.0, 2 * Z * W, W * W - 10.0])
    np.testing.assert_allclose(np.sort(lin.poles().real), np.sort(hand), rtol=1e-12)
    assert len(lin.unstable()) == 1 and "!!" in lin.table()


def test_untraceable_block_falls_back_to_finite_differences_and_says_why():
    # a user function in the loop (traceable = False): the same loop by differences
    middle = FunctionBlock(lambda t, u: (u[0],), inputs={"u": 1}, outputs={"y": 1})
    lin = linearize_continuous(p_loop(middle=middle), at=1.3, base_step=0.01)
    hand = np.array([[0.0, 1.0], [-(W * W + KP), -2 * Z * W]])
    assert lin.method == "finite differences"
    assert "'m'" in lin.note and "not traced" in lin.note
    np.testing.assert_allclose(lin.A, hand, rtol=1e-8, atol=1e-9)
    assert "central finite differences of the right-hand side" in lin.table()


def test_exact_and_finite_differences_agree_on_a_nonlinear_pendulum():
    exact = linearize_continuous(pendulum_loop(), at=0.6, base_step=0.01)
    by_differences = linearize_continuous(pendulum_loop(), at=0.6, base_step=0.01, exact=False)
    p = Pendulum()
    theta = exact.operating_point[0]
    hand = [[0.0, 1.0], [-p.g / p.length * math.cos(theta) - 2.5 / (p.m * p.length**2), -p.c]]
    np.testing.assert_allclose(exact.A, hand, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(by_differences.A, exact.A, rtol=1e-7, atol=1e-8)
    assert abs(theta - 0.9) > 1e-3  # the point moved off the initial state


def test_the_sampled_map_of_a_continuous_loop_gives_the_same_poles_through_log_z():
    # linearize_loop still works on a continuous diagram: one tick of the solver, z = e^{sT}
    d = p_loop()
    sim, start = at(d)
    lin = linearize_continuous(sim, state=start)
    sampled = linearize_loop(sim, state=start)
    s = np.log(sampled.poles().astype(complex)) / sampled.dt
    np.testing.assert_allclose(np.sort_complex(s), np.sort_complex(lin.poles()), atol=1e-6)


def test_loop_kinds():
    assert loop_kind(Simulator(p_loop(), base_step=0.01)).kind == "continuous"
    from blocks.library import LTI

    d = Diagram("hybrid")
    d.add("k", LTI(control.tf([1.0], [1.0, -0.5], 0.1), dt=0.1))
    d.add("p", Decay(with_input=True))
    d.connect("p.y", "k.u")
    d.connect("k.y", "p.u")
    kind = loop_kind(Simulator(d))
    assert kind.kind == "hybrid" and "'k'" in kind.why
    with pytest.raises(DiagramError, match="not continuous"):
        linearize_continuous(d, at=0.0)
    discrete = Diagram("discrete")
    discrete.add("g", Gain(2.0))
    discrete.add("c", Constant(1.0))
    discrete.connect("c.y", "g.u")
    assert loop_kind(Simulator(discrete, base_step=0.1)).kind == "discrete"


# -- analysis points ------------------------------------------------------------------------


def response(system, w):
    return complex(control.evalfr(system, 1j * w))


@pytest.mark.parametrize("signal", ["k.y", "e.y", "plant.y"])
def test_the_loop_broken_anywhere_is_kp_p(signal):
    # one loop: broken at any of its signals, L = Kp P(s)
    sim, start = at(p_loop())
    found = continuous_loop_transfer(sim, start, signal)
    assert found.method == "exact"
    L = found.system
    assert L.dt == 0
    for w in (0.1, 1.0, 2.0, 7.0, 40.0):
        assert frequency_response(L, np.array([w]))[0] == pytest.approx(
            response(KP * PLANT, w), rel=1e-12
        )


def test_closing_the_broken_loop_gives_back_the_exact_a():
    sim, start = at(pendulum_loop(), 0.6)
    G = -1.0 * continuous_loop_transfer(sim, start, "p.y").system  # u -> y
    A, B, C, D = (np.asarray(m) for m in (G.A, G.B, G.C, G.D))
    closed = A + B @ np.linalg.solve(np.eye(1) - D, C)
    np.testing.assert_allclose(closed, linearize_continuous(sim, state=start).A, atol=1e-14)


def test_margins_of_the_continuous_loop_are_the_hand_crossovers():
    # |L(jw)| = 1 for L = Kp/(s² + 2 z w s + w²): (w² - ω²)² + (2 z w ω)² = Kp², a quadratic
    # in ω²; the resonance lifts |L| over 1 between its two roots.
    sim, start = at(p_loop())
    (L,) = continuous_component_loops(sim, start, "k.y").values()
    found = crossings(L.system)
    b = (2 * Z * W) ** 2 - 2 * W * W
    roots = np.roots([1.0, b, W**4 - KP * KP])
    omegas = np.sort(np.sqrt(roots.real))
    hand = [
        (w, math.degrees(math.pi + np.angle(KP / (W * W - w * w + 2j * Z * W * w)))) for w in omegas
    ]
    assert len(found.gain_crossovers) == 2
    for (w, margin), (w_hand, margin_hand) in zip(found.gain_crossovers, hand, strict=True):
        assert w == pytest.approx(w_hand, rel=1e-6)
        assert margin == pytest.approx(margin_hand, rel=1e-5)
    _gm, pm, _sm, _wpc, _wgc, _wms = control.stability_margins(KP * PLANT)
    assert min(m for _, m in found.gain_crossovers) == pytest.approx(pm, rel=1e-5)
    assert found.phase_crossovers == []  # a second-order loop never reaches -180 deg
    assert found.continuous and found.unstable_open_loop == 0
    assert "open_loop_poles_on_imaginary_axis" in found.to_json()


def test_the_transfer_from_the_reference_is_the_closed_loop():
    sim, start = at(p_loop())
    found = continuous_signal_transfer(sim, start, "r.y", "plant.y")
    T = control.feedback(KP * PLANT, 1)
    for w in (0.0, 0.5, 2.6, 30.0):
        assert complex(control.evalfr(found.system, 1j * w)) == pytest.approx(
            response(T, w), rel=1e-12, abs=1e-15
        )


def test_an_untraceable_loop_transfer_falls_back_to_differences():
    middle = FunctionBlock(lambda t, u: (u[0],), inputs={"u": 1}, outputs={"y": 1})
    sim, start = at(p_loop(middle=middle))
    found = continuous_loop_transfer(sim, start, "k.y")
    assert found.method == "finite differences" and "not traced" in found.note
    for w in (0.1, 2.0, 40.0):
        assert frequency_response(found.system, np.array([w]))[0] == pytest.approx(
            response(KP * PLANT, w), rel=1e-7
        )
