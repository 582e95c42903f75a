"""The Zarr store: written chunk by chunk, each chunk done when its marker is; resumable."""

from __future__ import annotations

import os

import numpy as np
import pytest
import xarray as xr

from blocks.sweep import store as store_module
from blocks.sweep.chunk import run_chunk
from blocks.sweep.plan import plan_sweep
from blocks.sweep.store import SweepStore, SweepStoreError, to_grid

from .helpers import BLOWUP, PID


def written(out, plan, results, order):
    store = SweepStore.create(out, plan)
    for index in order:
        store.write(index, results[index])
    return store


def test_a_new_store_is_nan_until_written(tmp_path, plan, results):
    store = SweepStore.create(tmp_path / "out", plan)
    assert store.pending(plan) == [0, 1, 2, 3]
    ds = store.dataset()
    assert ds.sizes["member"] == 8 and np.isnan(ds["final_y"].values).all()
    assert not ds["done"].values.any() and list(ds["error"].values) == [""] * 8
    np.testing.assert_array_equal(ds["reference.final"].values, plan.coordinates["reference.final"])
    np.testing.assert_array_equal(ds["t"].values, plan.t)


def test_resumed_writes_give_the_dataset_of_one_uninterrupted_write(tmp_path, plan, results):
    whole = written(tmp_path / "whole", plan, results, range(4)).dataset()
    first = written(tmp_path / "parts", plan, results, [0, 2])
    again = SweepStore.open(tmp_path / "parts", plan)
    assert again.pending(plan) == [1, 3]
    for index in again.pending(plan):
        again.write(index, results[index])
    assert again.pending(plan) == [] and first.pending() == []
    xr.testing.assert_identical(again.dataset().load(), whole.load())
    assert whole["done"].values.all()
    np.testing.assert_array_equal(whole["final_y"].values[2:4], results[1].metrics["final_y"])


def test_a_chunk_whose_task_raised_is_computed_again_by_a_resume(tmp_path, plan, results):
    from blocks.sweep.chunk import ChunkResult

    store = written(tmp_path / "out", plan, results, [0, 2])
    store.write(1, ChunkResult.failed(plan.tasks[1], "MemoryError: (at chunk.py:1 in run)"))
    assert store.done() == [0, 1, 2]  # written, its members failed with the error
    assert store.errors()[2] == "MemoryError: (at chunk.py:1 in run)"
    assert SweepStore.open(tmp_path / "out", plan).pending(plan) == [1, 3]  # tried again
    store.write(1, results[1])
    assert store.pending(plan) == [3] and 2 not in store.errors()


def test_a_chunk_written_without_its_marker_is_computed_again(tmp_path, plan, results, monkeypatch):
    store = written(tmp_path / "out", plan, results, [0])
    real = store_module._write_atomic

    def crash(path, data):
        if path.parent.name == store_module.MARKERS:
            raise KeyboardInterrupt  # killed between the data and the marker
        real(path, data)

    monkeypatch.setattr(store_module, "_write_atomic", crash)
    with pytest.raises(KeyboardInterrupt):
        store.write(1, results[1])
    monkeypatch.undo()
    reopened = SweepStore.open(tmp_path / "out", plan)
    assert reopened.pending(plan) == [1, 2, 3]
    assert not reopened.dataset()["done"].values[2:4].any()
    for index in reopened.pending(plan):
        reopened.write(index, run_chunk(plan.tasks[index]))
    whole = written(tmp_path / "whole", plan, results, range(4)).dataset()
    xr.testing.assert_identical(reopened.dataset().load(), whole.load())
    assert not [n for n in os.listdir(tmp_path / "out" / "chunks") if n.startswith(".")]


def test_a_store_of_another_plan_is_refused(tmp_path, plan):
    SweepStore.create(tmp_path / "out", plan)
    other = plan_sweep(PID, duration=1.0, chunk=4, engine="interpreted")
    with pytest.raises(SweepStoreError, match="holds another sweep"):
        SweepStore.open(tmp_path / "out", other)
    with pytest.raises(SweepStoreError, match="holds another sweep"):
        SweepStore.open(tmp_path / "out").pending(other)
    with pytest.raises(SweepStoreError, match="holds a sweep's store"):
        SweepStore.create(tmp_path / "out", plan)
    with pytest.raises(SweepStoreError, match="holds no sweep"):
        SweepStore.open(tmp_path)
    engine = plan_sweep(PID, duration=1.0, chunk=2, engine="python")
    SweepStore.open(tmp_path / "out").check(engine)  # the engine is not the sweep


def test_errors_are_kept_per_member_and_the_grid_reshapes(tmp_path):
    plan = plan_sweep(BLOWUP, engine="interpreted")
    store = SweepStore.create(tmp_path / "out", plan)
    store.write(0, run_chunk(plan.tasks[0]))
    ds = store.dataset()
    failed = [i for i, e in enumerate(ds["error"].values) if e]
    assert failed == [1, 4] and "is not finite" in ds["error"].values[1]
    assert store.errors().keys() == {1, 4}
    grid = to_grid(ds)
    assert grid["last"].dims == ("a",) and list(grid["a"].values) == list(plan.coordinates["a"])
    assert grid["delay.y"].dims == ("a", "t", "delay.y_dim")


def test_to_grid_with_a_sample_dimension(tmp_path):
    path = tmp_path / "d.yaml"
    text = BLOWUP.read_text().replace(
        "    a: [0.5, 1e200, 0.9, -0.5, 1e250, 0.25]",
        "    a: [0.5, 0.25]\n    one.value: {uniform: [1, 2]}",
    )
    path.write_text(text.replace("  chunk: 6", "  samples: {n: 3, seed: 4}\n  chunk: 4"))
    plan = plan_sweep(path, engine="interpreted")
    store = SweepStore.create(tmp_path / "out", plan)
    for index in store.pending(plan):
        store.write(index, run_chunk(plan.tasks[index]))
    grid = to_grid(store.dataset())
    assert grid["last"].dims == ("a", "sample")
    assert grid["one.value"].dims == ("sample",)
    value, a = grid["one.value"].values, grid["a"].values
    expected = value[None, :] * (1 - a[:, None] ** 50) / (1 - a[:, None])
    np.testing.assert_allclose(grid["last"].values, expected, rtol=1e-12)
