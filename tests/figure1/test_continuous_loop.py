"""The continuous Figure 1 (diagrams/figure1_continuous.yaml) against the independent solve.

Every block of that diagram is continuous (dt 0): the filters, the update law and the
arm are integrated together by the run's solver, and the wall's contact is an event it
locates. tests/figure1/reference.py solves the same closed loop with scipy, by hand from
model.md, stopping at every wall crossing; both are run equally tight (DOP853, rtol 1e-10),
so they must agree to far better than the sampled loop does (1 mm, test_closed_loop.py).

The run records on a 10 ms grid instead of the file's 1 ms: every tick ends a solver
step, so the 1 ms grid costs ten times the steps (10,002 steps, about 80 s on the python
engine, against 1,055 steps and 4 s) for the same continuous solution.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.diagram_file import load_diagram
from blocks.engine.continuous import SolverOptions
from blocks.engine.simulator import Simulator
from blocks.library import AdaptiveImpedanceController, ImpedanceFilter, LambdaFilter, TwoLinkArm
from tests.figure1 import reference as R
from tests.figure1.build import SCENARIO, figure1

FILE = Path(__file__).parents[2] / "diagrams" / "figure1_continuous.yaml"
SOLVER = SolverOptions(method="dop853", rtol=1e-10, atol=1e-12)
GRID = 0.01  # s, the record grid of the run checked here (see above)


@pytest.fixture(scope="module")
def run():
    file = load_diagram(FILE)
    return Simulator(file.diagram, base_step=GRID, solver=SOLVER).run(file.duration)


@pytest.fixture(scope="module")
def reference():
    return R.solve(rtol=1e-10, atol=1e-12)


def test_the_file_is_figure1_with_every_block_continuous():
    file = load_diagram(FILE)
    assert file.base_step == 0.001 and file.duration == SCENARIO["duration"]
    built = figure1(dt=0.0)
    for name, block in built.blocks.items():
        assert type(file.diagram.blocks[name]) is type(block), name
    continuous = {
        "arm": TwoLinkArm,
        "impedance": ImpedanceFilter,
        "lambda_filter": LambdaFilter,
        "controller": AdaptiveImpedanceController,
    }
    for name, cls in continuous.items():
        block = file.diagram.blocks[name]
        assert isinstance(block, cls) and block.is_continuous and block.sample_time is None, name
    assert not any(b.sample_time for b in file.diagram.blocks.values())
    assert file.recorded == load_diagram(FILE.with_name("figure1.yaml")).recorded
    # the same blocks, wired the same way, run the same bits as the Python-built loop
    a = Simulator(file.diagram, base_step=GRID, solver=SOLVER).run(0.5)
    b = Simulator(built, base_step=GRID, solver=SOLVER).run(0.5)
    for signal in ("arm.x", "controller.theta_hat", "xi.y", "lambda_filter.v"):
        np.testing.assert_array_equal(a[signal], b[signal], err_msg=signal)


def test_the_loop_is_the_continuous_solution_within_a_micrometre(run, reference):
    t = run.t
    assert run.status == "completed" and t[-1] == pytest.approx(SCENARIO["duration"])
    states = reference.state(t)
    gaps = {
        "arm.x": np.abs(run["arm.x"] - reference.position(t)).max(),
        "arm.q": np.abs(run["arm.q"] - states[:, 0:2]).max(),
        "impedance.xa": np.abs(run["impedance.xa"] - states[:, 4:6]).max(),
        "controller.theta_hat": np.abs(run["controller.theta_hat"] - states[:, 10:12]).max(),
    }
    assert all(gap < 1e-6 for gap in gaps.values()), gaps
    # the loop's scenario: the arm complies at the wall, θ̂ climbs towards (m1, m2)
    assert run["arm.F"][-1, 0] == pytest.approx(-3.6, abs=0.1)
    assert np.all(np.abs(run["controller.theta_hat"][-1] - (1.0, 1.0)) < 0.06)


def test_contact_onset_is_the_reference_crossing(run, reference):
    events = run.metadata["solver"]["events"]
    assert [(e["surface"], e["direction"]) for e in events] == [("arm[0]", 1)]  # touches, stays
    onset = events[0]["t"]
    (_, crossing, _), _ = reference.pieces  # the reference stops at its one crossing
    assert onset == pytest.approx(crossing, abs=1e-9)
    assert onset == pytest.approx(5.05, abs=0.01)  # model.md
    F, t = run["arm.F"][:, 0], run.t
    assert np.all(F[t < onset] == 0.0) and np.all(F[t > onset] < 0.0)
