"""The continuous Figure 1 (diagrams/figure1_continuous.yaml) against the independent solve.

Every block of that diagram is continuous (dt 0): the filters, the update law and the
arm are integrated together by the run's solver, and the wall's contact is an event it
locates. tests/figure1/reference.py solves the same closed loop with scipy, by hand from
model.md, stopping at every wall crossing, here far tighter (DOP853, rtol 1e-13) than
any run checked against it.

No block of the diagram is sampled, so no tick ends a solver step: the rows on the
recording grid are the steps' dense output, as accurate as the tolerances make the
steps. At the file's settings (dopri5, rtol 1e-8, 1 ms grid) the end effector is within
1e-9 m of the tight solve; at rtol 1e-12 (dop853) within 1e-12 m.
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
SOLVER = SolverOptions(method="dop853", rtol=1e-12, atol=1e-14)
GRID = 0.01  # s, the record grid of the tight run checked here


@pytest.fixture(scope="module")
def run():
    file = load_diagram(FILE)
    return Simulator(file.diagram, base_step=GRID, solver=SOLVER).run(file.duration)


@pytest.fixture(scope="module")
def reference():
    return R.solve(rtol=1e-13, atol=1e-15)


def gaps(run, reference) -> dict[str, float]:
    """The largest distance of each state's rows from the reference solve."""
    t = run.t
    states = reference.state(t)
    return {
        "arm.x": np.abs(run["arm.x"] - reference.position(t)).max(),
        "arm.q": np.abs(run["arm.q"] - states[:, 0:2]).max(),
        "impedance.xa": np.abs(run["impedance.xa"] - states[:, 4:6]).max(),
        "controller.theta_hat": np.abs(run["controller.theta_hat"] - states[:, 10:12]).max(),
    }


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


def test_the_file_s_rows_are_within_a_nanometre_of_the_tight_solve(reference):
    # The file as it runs: its tolerances, its 1 ms grid, far fewer steps than ticks.
    file = load_diagram(FILE)
    run = Simulator(file.diagram, base_step=file.base_step, solver=file.solver)
    results = run.run(file.duration)
    assert results.metadata["solver"]["steps"] < 1_000 < len(results.t)
    found = gaps(results, reference)
    assert found["arm.x"] < 1e-9, found
    assert all(gap < 1e-8 for gap in found.values()), found


def test_the_loop_is_the_continuous_solution_within_a_picometre(run, reference):
    t = run.t
    assert run.status == "completed" and t[-1] == pytest.approx(SCENARIO["duration"])
    found = gaps(run, reference)
    assert found["arm.x"] < 1e-12, found
    assert all(gap < 1e-11 for gap in found.values()), found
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
