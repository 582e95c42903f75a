"""A chunk is one members run: it equals its members' single runs; failing members say why."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from blocks.sweep.chunk import ChunkResult, run_chunk
from blocks.sweep.plan import plan_sweep

from .helpers import BLOWUP, PID, single_run_metrics


def test_a_chunk_equals_the_single_runs_of_its_members():
    plan = plan_sweep(PID, duration=2.0, engine="interpreted")
    assert [(t.start, t.stop) for t in plan.tasks] == [(0, 4), (4, 8)]
    task = plan.tasks[1]
    result = run_chunk(task)
    assert result.errors == [None] * 4 and result.runs == 1
    metrics = dict(plan.spec.metrics)
    for i in range(task.members):
        member = {name: float(v[i]) for name, v in task.values.items()}
        alone, results = single_run_metrics(PID, member, metrics, duration=2.0)
        for name, value in alone.items():
            assert result.metrics[name][i] == pytest.approx(value, rel=1e-12, abs=1e-12), name
        np.testing.assert_array_equal(result.signals["plant.y"][i], results["plant.y"][::10])


def test_tasks_and_results_are_plain_data():
    plan = plan_sweep(PID, duration=1.0, engine="interpreted")
    task = pickle.loads(pickle.dumps(plan.tasks[0]))
    result = pickle.loads(pickle.dumps(run_chunk(task)))
    assert isinstance(result, ChunkResult) and result.index == 0 and result.members == 4
    assert result.signals["plant.y"].shape == (4, len(plan.t), 1)
    assert pickle.loads(pickle.dumps(plan)).fingerprint == plan.fingerprint


@pytest.mark.parametrize("engine", ["interpreted", "compiled"])
def test_diverging_members_record_their_error_and_the_others_are_intact(engine):
    plan = plan_sweep(BLOWUP, engine=engine)
    a = plan.coordinates["a"]
    assert list(a) == [0.5, 1e200, 0.9, -0.5, 1e250, 0.25]
    result = run_chunk(plan.tasks[0])
    assert result.engine == engine
    for i in (1, 4):
        assert result.errors[i] == (
            f"t = 0.02 s (tick 2): block 'gain' output y[0] of member {i} = np.float64(inf) "
            "is not finite; the run stopped there"
        )
        assert np.isnan(result.metrics["last"][i]) and np.isnan(result.signals["delay.y"][i]).all()
    healthy = [0, 2, 3, 5]
    assert [result.errors[i] for i in healthy] == [None] * 4
    for i in healthy:
        alone, _ = single_run_metrics(BLOWUP, {"a": float(a[i])}, dict(plan.spec.metrics))
        for name, value in alone.items():
            assert result.metrics[name][i] == pytest.approx(value, rel=1e-12), name


def test_a_member_that_cannot_run_with_members_runs_alone(tmp_path):
    """step_time takes Members when loaded but not when run: each member runs on its own."""
    path = tmp_path / "d.yaml"
    path.write_text(PID.read_text().replace("limit.upper: [2, 10]", "reference.step_time: [0.2]"))
    plan = plan_sweep(path, duration=1.0, engine="interpreted")
    result = run_chunk(plan.tasks[0])
    assert result.errors == [None] * 4 and result.runs > 1
    metrics = dict(plan.spec.metrics)
    for i in range(4):
        member = {name: float(v[i]) for name, v in plan.tasks[0].values.items()}
        alone, _ = single_run_metrics(path, member, metrics, duration=1.0)
        assert result.metrics["final_y"][i] == pytest.approx(alone["final_y"], rel=1e-12)


def test_the_failed_result_of_a_task():
    plan = plan_sweep(PID, duration=1.0, engine="interpreted")
    failed = ChunkResult.failed(plan.tasks[1], "worker died")
    assert (failed.start, failed.stop, failed.errors) == (4, 8, ["worker died"] * 4)
    assert np.isnan(failed.metrics["final_y"]).all()
