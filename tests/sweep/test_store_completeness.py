"""A chunk is done only if its data is all there: a Zarr file deleted, cut short or changed
after it was written makes its chunks read as not done (with an error saying so), and a
resume computes them again. The reproducer: a deleted data chunk read as "done, no error"
with NaN metrics."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from blocks.cli.main import main
from blocks.sweep.chunk import ChunkResult, run_chunk
from blocks.sweep.plan import plan_sweep
from blocks.sweep.store import ZARR, SweepStore

from .helpers import PID


def whole(out, plan, results) -> SweepStore:
    store = SweepStore.create(out, plan)
    for index, result in enumerate(results):
        store.write(index, result)
    return store


def test_a_deleted_data_chunk_is_missing_on_read_and_computed_again(tmp_path, plan, results):
    reference = whole(tmp_path / "reference", plan, results).dataset().load()
    store = whole(tmp_path / "out", plan, results)
    assert store.missing() == {} and store.pending(plan) == []
    (tmp_path / "out" / ZARR / "final_y" / "c" / "1").unlink()  # members 2 and 3
    store = SweepStore.open(tmp_path / "out", plan)
    assert store.missing() == {1: f"{ZARR}/final_y/c/1: missing"}
    ds = store.dataset()
    assert list(ds["done"].values) == [True, True, False, False, True, True, True, True]
    assert ds["error"].values[2].startswith("chunk 1: its data is not all there (")
    assert ds.attrs["missing_chunks"] == [1]
    assert store.done() == [0, 2, 3] and store.pending(plan) == [1]
    assert 2 not in store.errors() and 3 not in store.errors()
    store.write(1, results[1])
    assert store.missing() == {} and store.pending(plan) == []
    xr.testing.assert_identical(store.dataset().load(), reference)


def test_a_cut_short_or_changed_file_is_found(tmp_path, plan, results):
    store = whole(tmp_path / "out", plan, results)
    kept = tmp_path / "out" / ZARR / "plant.y" / "c" / "2" / "0" / "0"
    data = kept.read_bytes()
    kept.write_bytes(data[: len(data) // 2])
    assert store.missing() == {2: f"{ZARR}/plant.y/c/2/0/0: {len(data) // 2} bytes where "
                                  f"{len(data)} were written"}  # fmt: skip
    kept.write_bytes(data[:-1] + bytes([data[-1] ^ 0xFF]))  # the same size, another byte
    store = SweepStore.open(tmp_path / "out", plan)
    assert store.missing() == {}  # on read: sizes only (no file is read)
    assert store.missing(deep=True) == {2: f"{ZARR}/plant.y/c/2/0/0: changed since it was written"}
    assert store.pending(plan) == [2]  # a resume reads every file


def test_a_chunk_of_nan_alone_is_written_and_whole(tmp_path, plan):
    store = SweepStore.create(tmp_path / "out", plan)
    failed = ChunkResult.failed(plan.tasks[0], "RuntimeError: no")  # every value NaN
    store.write(0, failed)
    assert (tmp_path / "out" / ZARR / "final_y" / "c" / "0").is_file()
    assert store.missing() == {} and store.marked() == [0]
    assert store.pending(plan) == [0, 1, 2, 3]  # a chunk whose task raised: tried again


def test_a_file_two_chunks_share_is_judged_by_the_last_write(tmp_path, results):
    """pid.dt is structural (a sample time: one value per run): groups of 4 members cut in
    chunks of 3 and 1, the Zarr chunks of 3: chunk 1 (member 3) and chunk 2 (members 4-6)
    share one."""
    sets = ["limit.upper=10", "pid.dt={values: [0.01, 0.02]}"]
    plan = plan_sweep(PID, sets=sets, duration=1.0, chunk=3, engine="interpreted")
    assert plan.structural == ["pid.dt"]
    assert [(t.start, t.stop) for t in plan.tasks] == [(0, 3), (3, 4), (4, 7), (7, 8)]
    computed = [run_chunk(task) for task in plan.tasks]
    store = whole(tmp_path / "out", plan, computed)
    assert store.missing(deep=True) == {} and store.pending(plan) == []
    shared = tmp_path / "out" / ZARR / "final_y" / "c" / "1"
    shared.unlink()
    assert sorted(store.missing()) == [1, 2]  # both had data in it
    for index in store.pending(plan):
        store.write(index, computed[index])
    assert store.missing(deep=True) == {}
    np.testing.assert_array_equal(
        store.dataset()["final_y"].values, np.concatenate([r.metrics["final_y"] for r in computed])
    )


@pytest.mark.slow
def test_a_resume_says_which_chunks_are_computed_again(tmp_path, plan, results, capsys):
    store = whole(tmp_path / "out", plan, results)
    (tmp_path / "out" / ZARR / "overshoot" / "c" / "3").unlink()
    argv = ["sweep", str(PID), "--duration", "1", "--chunk", "2", "--engine", "interpreted"]
    code = main([*argv, "--out", str(tmp_path / "out"), "--resume", "--workers", "1"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert (
        "note: 1 chunk written before lacks data: computed again "
        f"(chunk 3: {ZARR}/overshoot/c/3: missing)"
    ) in captured.err
    assert "8 of 8 members done, 0 failed, 2 computed" in captured.out
    assert store.missing(deep=True) == {}
