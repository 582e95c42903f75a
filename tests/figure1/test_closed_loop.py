"""Figure 1 run end to end: the YAML file, the paper's claims, an independent continuous solve.

One 10 s run of ``diagrams/figure1.yaml`` and one tight scipy solve of the
continuous closed loop (tests/figure1/reference.py) are shared by the tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.diagram_file import load_diagram
from blocks.engine.diagram import Diagram
from blocks.engine.simulator import Simulator
from blocks.errors import SimulationError
from blocks.library import TwoLinkArm
from tests.figure1 import reference as R
from tests.figure1.build import SCENARIO, figure1

FIGURE1 = Path(__file__).parents[2] / "diagrams" / "figure1.yaml"
THETA = np.array([SCENARIO["m1"], SCENARIO["m2"]])
TOUCH = 5.05  # s, first contact (model.md)


@pytest.fixture(scope="module")
def run():
    file = load_diagram(FIGURE1)
    return Simulator(file.diagram, base_step=file.base_step).run(file.duration)


@pytest.fixture(scope="module")
def continuous():
    return R.solve(rtol=1e-9, atol=1e-11)


def lyapunov(q, v, theta_hat):
    """V = ½(θ̃ᵀ Γ⁻¹ θ̃ + vᵀ H(q) v) with the true θ, row by row."""
    out = np.empty(len(q))
    for i, (qi, vi, ti) in enumerate(zip(q, v, theta_hat, strict=True)):
        H = R.cartesian_model(qi, np.zeros(2), *THETA, SCENARIO)[0]
        err = ti - THETA
        out[i] = 0.5 * (err @ err / SCENARIO["Gamma"] + vi @ H @ vi)
    return out


def test_yaml_file_is_the_python_built_diagram(run):
    built = Simulator(figure1()).run(2.0)
    n = len(built.t)
    for name in ("arm.x", "arm.F", "controller.theta_hat", "xi.y", "xi_dot.y"):
        np.testing.assert_array_equal(run[name][:n], built[name], err_msg=name)
    file = load_diagram(FIGURE1)
    for name, block in figure1().blocks.items():
        if name != "recorder":
            assert type(file.diagram.blocks[name]) is type(block), name


def test_the_scenario_of_model_md(run):
    t, F = run.t, run["arm.F"][:, 0]
    first = t[np.argmax(F != 0.0)]
    assert first == pytest.approx(TOUCH, abs=0.01)
    assert np.all(F[t < first] == 0.0)
    assert F[-1] == pytest.approx(-3.6, abs=0.1)
    theta = run["controller.theta_hat"]
    assert np.all(np.abs(theta[-1] - THETA) < 0.06)
    xi = run["xi.y"]
    assert np.abs(xi[t > 2.0]).max() < 6e-3  # a few millimetres after the start-up
    assert np.abs(run["xi_dot.y"][t > 6.0]).max() < 0.01


def test_agrees_with_the_continuous_solve_within_a_millimetre(run, continuous):
    gap = np.abs(run["arm.x"] - continuous.position(run.t)).max()
    assert gap < 1e-3
    theta_gap = np.abs(run["controller.theta_hat"] - continuous.state(run.t)[:, 10:12]).max()
    assert theta_gap < 5e-3


def test_the_gap_shrinks_with_the_sample_time(run, continuous):
    gaps = {}
    for dt in (0.004, 0.002):
        r = Simulator(figure1(dt=dt)).run(10.0)
        gaps[dt] = np.abs(r["arm.x"] - continuous.position(r.t)).max()
    gaps[0.001] = np.abs(run["arm.x"] - continuous.position(run.t)).max()
    assert gaps[0.004] > gaps[0.002] > gaps[0.001]
    # first order in dt (sample and hold): halving dt about halves the gap
    assert 1.6 < gaps[0.004] / gaps[0.002] < 2.4
    assert 1.6 < gaps[0.002] / gaps[0.001] < 2.4


def test_lyapunov_function_never_increases_continuous(continuous):
    t = np.linspace(0.0, 10.0, 4001)
    states = continuous.state(t)
    sig = [R.signals(ti, si, continuous.params) for ti, si in zip(t, states, strict=True)]
    v = np.array([s["v"] for s in sig])
    V = lyapunov(states[:, 0:2], v, states[:, 10:12])
    assert V[0] == pytest.approx(2.0, abs=0.02)  # θ̃(0) = −θ dominates
    assert np.diff(V).max() < 1e-9 * V[0]
    assert V[-1] < 1e-3 * V[0]
    # and V̇ = −λ vᵀHv: the decrease is what the trapezoid of −λ vᵀHv predicts
    H = [R.cartesian_model(q, np.zeros(2), *THETA, SCENARIO)[0] for q in states[:, 0:2]]
    rate = np.array([-SCENARIO["lam"] * vi @ Hi @ vi for vi, Hi in zip(v, H, strict=True)])
    free, contact = t <= TOUCH, t >= TOUCH + 0.1
    for part in (free, contact):
        tt, VV, rr = t[part], V[part], rate[part]
        predicted = np.sum(0.5 * (rr[1:] + rr[:-1]) * np.diff(tt))
        assert VV[-1] - VV[0] == pytest.approx(predicted, rel=2e-3)


def test_lyapunov_function_never_increases_sampled_run(run):
    V = lyapunov(run["arm.q"], run["lambda_filter.v"], run["controller.theta_hat"])
    dV = np.diff(V)
    t = run.t[1:]
    free, contact = t < TOUCH - 0.01, t > TOUCH + 0.01
    assert dV[free].max() <= 0.0
    assert dV[contact].max() <= 0.0
    # at the instant of contact the held force lags the wall by up to one sample: a tiny rise
    assert dV.max() < 1e-3 * V[np.argmax(dV)]
    assert V[-1] < 1e-3 * V[0]


def test_static_compliance_at_the_wall():
    """xd held still beyond the wall: x1 settles at (K x1d + ke x1e)/(K + ke)."""
    x1d = 0.7
    d = figure1(xd=(str(x1d), "0.0"), X0=(0.6, 0.0), theta0=(1.0, 1.0))
    r = Simulator(d).run(6.0)
    K, ke, x1e = SCENARIO["K"], SCENARIO["ke"], SCENARIO["x1e"]
    expected = (K * x1d + ke * x1e) / (K + ke)
    late = r.t > 4.0
    assert np.abs(r["arm.x"][late, 0] - expected).max() < 1e-6
    assert r["arm.F"][-1, 0] == pytest.approx(-K * (x1d - expected), rel=1e-4)
    assert np.abs(r["arm.x"][late, 1]).max() < 1e-6


def test_the_literal_sign_of_the_paper_runs_into_the_singularity():
    with pytest.raises(SimulationError, match="singular configuration") as info:
        Simulator(figure1(force_sign="literal")).run(10.0)
    err = info.value
    assert err.block == "arm"
    assert TOUCH < err.time < TOUCH + 0.5  # about a quarter of a second after the touch
    partial = err.results
    assert partial.status == "failed"
    x1 = partial["arm.x"][:, 0]
    assert x1.max() > SCENARIO["x1e"] + 0.2  # it pushed itself deep into the wall


def test_a_free_run_never_touches_the_wall():
    r = Simulator(figure1(wall=False)).run(6.0)
    assert np.all(r["arm.F"] == 0.0)
    assert r["arm.x"][-1, 0] > SCENARIO["x1e"]  # it goes where the wall was


def test_arm_integration_error_against_a_tight_solve(run):
    """Each 1 ms advance of the arm (RK4, default substeps, Fa held) against DOP853 at 1e-12.

    Checked where it is hardest: the start (the arm sags, θ̂ = 0) and the first
    contact (the wall's damping switches on inside a step).
    """
    t = run.t
    states = np.hstack([run["arm.q"], run["arm.qd"]])
    window = ((t < 0.1) | ((t > TOUCH - 0.05) & (t < TOUCH + 0.1)))[:-1]
    nxt = R.arm_steps(states[:-1][window], run["controller.Fa"][:-1][window], SCENARIO["dt"])
    x_tight = np.array([R.forward_kinematics(q, SCENARIO) for q in nxt[:, 0:2]])
    local = np.abs(x_tight - run["arm.x"][1:][window]).max()
    assert local < 1e-7  # m per sample


def test_default_substeps_are_converged_over_the_scenario(run):
    """The whole closed loop with 16 RK4 substeps per sample moves the arm by < 1e-6 m."""
    fine = Simulator(figure1(substeps=16)).run(6.0)
    n = len(fine.t)
    assert np.abs(fine["arm.x"] - run["arm.x"][:n]).max() < 1e-6


def test_members_run_of_figure1_matches_single_runs():
    """Member arrays through every Figure 1 kernel: two walls, masses and adaptation gains."""
    from blocks.engine.members import Members

    walls, masses, gains = (0.52, 0.6), (0.8, 1.3), (0.5, 2.0)
    both = Simulator(
        figure1(x1e=Members(list(walls)), m2=Members(list(masses)), Gamma=Members(list(gains)))
    ).run(0.6)
    assert both.members == 2
    for i, (x1e, m2, gamma) in enumerate(zip(walls, masses, gains, strict=True)):
        one = Simulator(figure1(x1e=x1e, m2=m2, Gamma=gamma)).run(0.6)
        for name in ("arm.x", "arm.F", "controller.theta_hat", "xi.y", "lambda_filter.v"):
            np.testing.assert_allclose(both[name][i], one[name], rtol=1e-12, atol=1e-12)
    assert np.any(both["arm.F"][0][:, 0] < 0) and np.all(both["arm.F"][1] == 0)


class ScipyArm(TwoLinkArm):
    """The arm block with its RK4 replaced by a tight DOP853 solve of the same sample interval."""

    def kernels(self, backend):
        output, _ = super().kernels(backend)
        dt = float(self.dt)

        def update(t, state, inputs):
            return tuple(R.arm_steps(np.array([state]), np.array([inputs[0]]), dt)[0])

        return output, update


@pytest.mark.slow
def test_arm_integration_error_over_the_whole_closed_loop(run):
    """Figure 1 with every 1 ms arm advance solved by scipy at rtol 1e-12: RK4 within 1e-6 m."""
    d = figure1()
    tight = ScipyArm(**d.blocks["arm"].parameters())
    reference = Diagram("figure1_scipy_arm")
    for name, block in d.blocks.items():
        if name != "recorder":
            reference.add(name, tight if name == "arm" else block)
    for c in d.connections:
        if c.target.block != "recorder":
            reference.connect(str(c.source), str(c.target))
    reference.record("arm.x")
    r = Simulator(reference).run(6.0)  # free motion, first contact and a second of it
    assert np.abs(r["arm.x"] - run["arm.x"][: len(r.t)]).max() < 1e-6


def test_generated_python_is_the_interpreted_run(run):
    """The python engine (the traced tick as generated Python) gives the same run, bit for bit."""
    file = load_diagram(FIGURE1)
    fused = Simulator(file.diagram, base_step=file.base_step, engine="python")
    assert fused.generated_source is not None and "blk" not in fused.generated_source
    interpreted = Simulator(file.diagram, base_step=file.base_step, fused=False).run(2.0)
    n = len(interpreted.t)
    for name in interpreted.signals:
        np.testing.assert_array_equal(run[name][:n], interpreted[name], err_msg=name)
    with pytest.raises(SimulationError, match="singular configuration") as info:
        Simulator(figure1(force_sign="literal"), fused=False).run(10.0)
    assert info.value.block == "arm"
