"""The continuous Figure 1's closed loop at t = 2 s (free motion), against two other computations.

* central differences of the same right-hand side (the exact Jacobian's check);
* the sampled map of the same continuous run over one tick (solver and finite
  differences), whose poles s = ln(z)/T must be the exact ones;
* the discrete Figure 1 (figure1.yaml's blocks at dt), whose closed-loop poles
  ln(z)/dt converge to the continuous ones as O(dt): halving dt halves the gap.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks import Simulator
from blocks.analysis import linearize_continuous, linearize_loop
from blocks.analysis.linearize import run_state_at
from blocks.diagram_file import load_diagram
from tests.figure1.build import figure1

FILE = Path(__file__).resolve().parents[2] / "diagrams" / "figure1_continuous.yaml"


@pytest.fixture(scope="module")
def at_two():
    """The continuous Figure 1's simulator, its run state at t = 2 s and its linearization."""
    loaded = load_diagram(FILE)
    sim = Simulator(loaded.diagram, base_step=loaded.base_step, solver=loaded.solver)
    sim, state = run_state_at(sim, at=2.0)
    return sim, state, linearize_continuous(sim, state=state)


def by_real_part(poles) -> np.ndarray:
    return np.array(sorted(np.asarray(poles, dtype=complex), key=lambda s: (-s.real, s.imag)))


def test_all_poles_in_the_left_half_plane_with_the_impedance_poles_exact(at_two):
    _, _, lin = at_two
    assert lin.method == "exact"
    assert len(lin.names) == 12  # arm 4, impedance 4, lambda filter 2, theta_hat 2
    assert lin.unstable() == []
    assert all(m.s.real < 0 for m in lin.modes())
    assert lin.held_modes == {"arm.state[4]": 0.0}  # off the wall
    # Off the wall F = 0 whatever the state: the filter's double pole per axis is exact.
    assert sum(abs(m.s + 5.0) < 1e-6 for m in lin.modes()) == 4


def test_the_exact_jacobian_equals_central_differences(at_two):
    sim, state, lin = at_two
    by_differences = linearize_continuous(sim, state=state, exact=False)
    scale = np.max(np.abs(lin.A))
    assert np.max(np.abs(by_differences.A - lin.A)) < 1e-8 * scale


def test_the_sampled_map_of_the_same_run_has_the_same_poles(at_two):
    sim, state, lin = at_two
    sampled = linearize_loop(sim, state=state)
    s = np.log(sampled.poles().astype(complex)) / sampled.dt
    s = np.delete(s, np.argmin(np.abs(s)))  # the held contact mode: z = 1, s = 0
    np.testing.assert_allclose(by_real_part(s), by_real_part(lin.poles()), atol=5e-4)


def test_the_discrete_figure1_converges_to_it_as_order_dt(at_two):
    _, _, lin = at_two
    exact = by_real_part(lin.poles())
    gaps = []
    for dt in (0.001, 0.0005):
        discrete = linearize_loop(figure1(dt=dt), at=2.0)
        s = by_real_part(np.log(discrete.poles().astype(complex)) / discrete.dt)
        gaps.append(np.abs(s - exact))
    slow = np.abs(exact) < 3.0  # theta_hat and the tracking error's slow roots
    assert np.all(gaps[0][slow] < 20 * 0.001 * np.maximum(1.0, np.abs(exact[slow])))
    moved = np.abs(exact + 5.0) > 1e-3  # the impedance poles are -5 in both (no gap to halve)
    np.testing.assert_allclose(gaps[1][moved] / gaps[0][moved], 0.5, atol=0.05)
