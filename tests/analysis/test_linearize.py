"""The closed-loop linearization against discrete loops derived by hand."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from blocks.analysis import linearize_loop
from blocks.analysis.state_vector import copy_state, layout_for
from blocks.engine import Diagram, Simulator
from blocks.errors import SimulationError
from blocks.library import LTI, Constant, Gain, Sine, Sum, UnitDelay

TAU, PLANT_GAIN, KP, T = 0.05, 2.0, 2.0, 0.01  # Kp b = 0.725: a stable loop


def plant_coefficients(T: float) -> tuple[float, float]:
    """ZOH of K/(tau s + 1): x+ = a x + b u."""
    a = math.exp(-T / TAU)
    return a, PLANT_GAIN * (1 - a)


def loop(controller_dt: float | None = None, reference=None, kp: float = KP) -> Diagram:
    """r -> (r - y) -> Kp -> unit delay -> plant -> y, fed back."""
    d = Diagram("hand_loop")
    d.add("r", reference if reference is not None else Constant(1.0))
    d.add("e", Sum("+-"))
    d.add("kp", Gain(kp))
    d.add("delay", UnitDelay(dt=controller_dt))
    d.add("plant", LTI(control.tf([PLANT_GAIN], [TAU, 1]), dt=T))
    d.connect("r.y", "e.u1")
    d.connect("plant.y", "e.u2")
    d.connect("e.y", "kp.u")
    d.connect("kp.y", "delay.u")
    d.connect("delay.y", "plant.u")
    return d


def test_single_rate_loop_has_the_hand_derived_poles():
    # x+ = a x + b s,  s+ = Kp (r - x):  z^2 - a z + Kp b = 0.
    a, b = plant_coefficients(T)
    lin = linearize_loop(loop(), at=0.3)
    assert lin.dt == pytest.approx(T)
    assert lin.period_ticks == 1
    assert lin.names == ["delay.state[0]", "plant.state[0]"]
    assert lin.unstable() == []
    # The plant's realization of K/(tau s + 1) may scale its state; compare invariants.
    expected = np.sort_complex(np.roots([1, -a, KP * b]))
    np.testing.assert_allclose(np.sort_complex(lin.poles()), expected, atol=1e-9)
    assert isinstance(lin.system, control.StateSpace)
    assert control.isdtime(lin.system, strict=True)
    np.testing.assert_allclose(np.sort_complex(control.poles(lin.system)), expected, atol=1e-9)


def test_unstable_gain_gives_a_pole_outside_the_unit_circle():
    # z^2 - a z + Kp b: the product of the poles is Kp b, here 1.2 > 1.
    _, b = plant_coefficients(T)
    d = loop(kp=1.2 / b)
    lin = linearize_loop(d, at=0.0)
    assert len(lin.unstable()) == 2
    assert all(m.s.real > 0 for m in lin.unstable())
    assert "!!" in lin.table()
    np.testing.assert_allclose(np.prod(lin.poles()).real, 1.2, rtol=1e-9)


def test_two_rate_loop_is_linearized_over_the_hyperperiod():
    # Controller (delay) every 2T, plant every T. From an even tick:
    # x2 = a^2 x + (1 + a) b s,  s' = Kp (r - x).
    a, b = plant_coefficients(T)
    d = loop(controller_dt=2 * T)
    lin = linearize_loop(d, at=0.4)
    assert lin.period_ticks == 2
    assert lin.dt == pytest.approx(2 * T)
    expected = np.sort_complex(np.roots([1, -(a**2), KP * (1 + a) * b]))
    np.testing.assert_allclose(np.sort_complex(lin.poles()), expected, atol=1e-9)


def test_window_off_the_hyperperiod_start_keeps_held_outputs_as_state():
    # From an odd tick the delay does not hit first: its held output is a state, and the
    # monodromy map has the same non-zero eigenvalues plus a zero one.
    a, b = plant_coefficients(T)
    d = loop(controller_dt=2 * T)
    lin = linearize_loop(d, at=0.41)
    assert lin.names[-1] == "delay.y[0] (held)"
    expected = np.roots([1, -(a**2), KP * (1 + a) * b])
    poles = lin.poles()
    nonzero = np.sort_complex(poles[np.abs(poles) > 1e-9])
    np.testing.assert_allclose(nonzero, np.sort_complex(expected), atol=1e-9)
    assert np.sum(np.abs(poles) <= 1e-9) == 1


def test_time_varying_source_is_held_on_its_nominal_trajectory():
    # A sine reference enters affinely: the Jacobian does not see it at all.
    a, b = plant_coefficients(T)
    lin = linearize_loop(loop(reference=Sine(amplitude=2.0, frequency=1.5)), at=0.77)
    expected = np.sort_complex(np.roots([1, -a, KP * b]))
    np.testing.assert_allclose(np.sort_complex(lin.poles()), expected, atol=1e-9)


def test_operating_point_from_a_run_state():
    d = loop()
    sim = Simulator(d)
    state = sim.initial_state()
    sim.advance(state, 20)
    by_state = linearize_loop(sim, state=copy_state(state))
    by_time = linearize_loop(d, at=20 * T)
    np.testing.assert_allclose(by_state.A, by_time.A, atol=1e-10)
    np.testing.assert_allclose(by_state.operating_point, by_time.operating_point)


def test_flatten_unflatten_round_trip():
    sim = Simulator(loop(controller_dt=2 * T))
    state = sim.initial_state()
    sim.advance(state, 7)
    layout = layout_for(sim, state.k)
    x = layout.flatten(state)
    again = layout.unflatten(x, state)
    assert again.states == state.states
    assert again.values == state.values
    changed = layout.unflatten(x + 1.0, state)
    np.testing.assert_allclose(layout.flatten(changed), x + 1.0)


def test_bad_requests_are_refused():
    with pytest.raises(SimulationError, match="exactly one"):
        linearize_loop(loop())
    with pytest.raises(SimulationError, match=">= 0"):
        linearize_loop(loop(), at=-1.0)


def test_a_kink_in_the_tick_map_is_reported():
    from blocks.library import DiscreteCallable

    # x+ = 0.5 |x| + 0.25 y, y+ = 0.5 y: at x = 0 the map has a kink in x, none in y.
    d = Diagram("kink")
    d.add(
        "k",
        DiscreteCallable(
            output=lambda t, s, u: (),
            update=lambda t, s, u: (0.5 * abs(s[0]) + 0.25 * s[1], 0.5 * s[1]),
            initial_state=(0.0, 0.0),
            dt=0.1,
        ),
    )
    lin = linearize_loop(d, at=0.0)
    assert lin.nonsmooth == ["k.state[0]"]
    assert "not smooth" in lin.table()
