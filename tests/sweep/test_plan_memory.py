"""Planning a sweep costs memory of a chunk, not of its members: 10^8 members (the allowed
most) plan in the memory 100 do, and each task is made from the dimensions' definitions
with the values a materialized sweep would give it."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from blocks.diagram_file import load_text
from blocks.sweep import store as store_module
from blocks.sweep.plan import plan_sweep
from blocks.sweep.spec import MAX_MEMBERS, Samples, unit_rows, unit_sample
from blocks.sweep.store import SweepStore

from .helpers import lag

LAG = lag(0.01, 0.1)


@pytest.fixture(name="lag")
def lag_file(tmp_path):
    path = tmp_path / "lag.yaml"
    path.write_text(LAG + "sweep:\n  metrics: {last: final(state.y)}\n")
    return path


def peak_bytes(action) -> tuple[int, object]:
    """The peak of memory allocated while ``action()`` runs (tracemalloc), and its result."""
    tracemalloc.start()
    try:
        result = action()
        return tracemalloc.get_traced_memory()[1], result
    finally:
        tracemalloc.stop()


def plan_and_tasks(path, sets):
    plan = plan_sweep(path, sets=sets)
    tasks = [plan.tasks[0], plan.tasks[len(plan.tasks) // 2], plan.tasks[-1]]
    return plan, tasks


def test_ten_to_the_eight_members_plan_in_the_memory_of_a_hundred(lag):
    small = ["k={linspace: [1, 2, 10]}", "r={logspace: [0, 1, 10]}"]
    large = ["k={linspace: [1, 2, 10000]}", "r={logspace: [0, 1, 10000]}"]
    plan_sweep(lag, sets=small)  # imports and caches: not the plan's
    small_peak, _ = peak_bytes(lambda: plan_and_tasks(lag, small))
    large_peak, (plan, tasks) = peak_bytes(lambda: plan_and_tasks(lag, large))
    assert plan.members == MAX_MEMBERS == 10**8
    assert len(plan.tasks) == 10**8 // 256  # 256 members a chunk
    # A materialized plan holds 2 x 800 MB of values (and 5 GB was measured); this one a chunk's.
    assert large_peak < small_peak + 1_000_000, (small_peak, large_peak)
    middle = tasks[1]
    members = np.arange(middle.start, middle.stop)
    np.testing.assert_array_equal(middle.values["k"], np.linspace(1, 2, 10000)[members // 10000])
    np.testing.assert_array_equal(middle.values["r"], np.logspace(0, 1, 10000)[members % 10000])
    assert tasks[-1].stop == 10**8


def test_a_check_of_a_sweep_of_ten_to_the_eight_members_holds_no_member(lag):
    text = LAG + (
        "sweep:\n  parameters:\n    k: {linspace: [1, 2, 100000000]}\n"
        "  metrics: {last: final(state.y)}\n"
    )
    peak, file = peak_bytes(lambda: load_text(text, "lag.yaml"))  # one grid of 10^8 values
    assert file.sweep.members == 10**8 and peak < 20_000_000, peak
    (grid,) = file.sweep.grids
    assert grid.at(np.array([0, 10**8 - 1])).tolist() == [1.0, 2.0]


@pytest.mark.parametrize("method", ["random", "sobol", "lhs"])
def test_rows_of_a_sample_drawn_alone_are_the_rows_of_the_whole_draw(method):
    samples = Samples(1000, method, 7)
    whole = unit_sample(samples, 3)
    for first, count in [(0, 10), (500, 256), (990, 10), (3, 1), (0, 1000)]:
        np.testing.assert_array_equal(unit_rows(samples, 3, first, count), whole[first:][:count])
    np.testing.assert_array_equal(unit_rows(samples, 3, 100, 5), whole[100:105])  # backwards


def test_each_task_holds_the_values_of_the_materialized_sweep(tmp_path):
    """u_max (structural: a saturation's limits are one value per run) x k x a sample of 5
    points, in chunks of 4: the chunks of each group of 10 members cross the sample's wrap."""
    path = tmp_path / "lag.yaml"
    path.write_text(
        LAG + "sweep:\n  parameters:\n    u_max: [1, 2, 3]\n    k: [4, 5]\n"
        "    r: {uniform: [0, 1]}\n  samples: {n: 5, method: sobol, seed: 2}\n"
        "  metrics: {last: final(state.y)}\n  chunk: 4\n"
    )
    plan = plan_sweep(path)
    assert plan.structural == ["u_max"] and plan.members == 30
    drawn = plan.spec.draw()["r"]
    member = np.arange(30)
    expected = {
        "u_max": np.array([1.0, 2, 3])[member // 10],
        "k": np.array([4.0, 5])[member // 5 % 2],
    }
    expected["r"] = drawn[member % 5]
    covered = []
    for task in plan.tasks:
        rows = slice(task.start, task.stop)
        assert task.structural == {"u_max": expected["u_max"][task.start]}
        assert np.all(expected["u_max"][rows] == task.structural["u_max"])  # one group each
        for name in ("k", "r"):
            np.testing.assert_array_equal(task.values[name], expected[name][rows])
        covered += range(task.start, task.stop)
    assert covered == list(range(30))
    assert [len(range(t.start, t.stop)) for t in plan.tasks] == [4, 4, 2] * 3
    for name, values in plan.coordinates.items():
        np.testing.assert_array_equal(values, expected[name])


def test_a_large_store_is_made_a_block_at_a_time(lag, tmp_path, monkeypatch):
    monkeypatch.setattr(store_module, "COORDINATE_BLOCK", 1 << 14)  # 128 kB blocks: small files

    def create(k: int, name: str):
        plan = plan_sweep(lag, sets=[f"k={{linspace: [1, 2, {k}]}}", "r={linspace: [0, 1, 256]}"])
        return plan, SweepStore.create(tmp_path / name, plan)

    create(256, "warm")  # zarr's own first allocations, and a few blocks
    small_peak, _ = peak_bytes(lambda: create(256, "small"))  # 2**16 members, 4 blocks
    large_peak, (plan, store) = peak_bytes(lambda: create(4096, "large"))  # 2**20, 64 blocks
    # materialized, the member index and two parameters are 3 x 8 MB
    assert plan.members == 2**20
    assert large_peak < small_peak + 1_000_000, (small_peak, large_peak)
    ds = store.dataset()
    some = np.array([0, 5, 2**16 + 3, 2**20 - 1])
    np.testing.assert_array_equal(ds["member"].values[some], some)
    np.testing.assert_array_equal(ds["k"].values[some], np.linspace(1, 2, 4096)[some // 256])
    np.testing.assert_array_equal(ds["r"].values[some], np.linspace(0, 1, 256)[some % 256])
