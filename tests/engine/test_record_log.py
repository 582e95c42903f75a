"""Recorder logs: rows packed into arrays, spilled to a temporary file past a memory budget."""

from __future__ import annotations

import numpy as np
import pytest

from blocks import Diagram, Members, Simulator
from blocks.engine.record_log import RecordLog
from blocks.library import Gain, Sine


def test_a_log_over_its_budget_keeps_its_rows_on_disk_in_order():
    log = RecordLog(budget=1000)
    expected = []
    k = 0
    for chunk in range(20):
        for _ in range(30):
            row = (k, float(k) * 0.5, -float(k))
            log.append(row)
            expected.append(row)
            k += 1
        if chunk % 3 == 1:  # a block of rows from the compiled engine between single rows
            ticks = np.arange(k, k + 7)
            rows = np.column_stack([ticks * 0.5, -ticks.astype(float)])
            log.add_block(ticks, rows)
            expected += [(int(t), *r) for t, r in zip(ticks, rows.tolist(), strict=True)]
            k += 7
        log.compact(None)
        in_memory = sum(p[1].nbytes for p in log._pieces if not isinstance(p, list))
        assert in_memory <= 1000
    ticks, data = log.columns(None, 2)
    assert isinstance(data, np.memmap) or isinstance(data.base, np.memmap)
    assert np.array_equal(np.column_stack([ticks, data]), np.asarray(expected, dtype=float))


def test_members_rows_spill_and_come_back_member_first():
    log = RecordLog(budget=0)
    blocks = [np.random.default_rng(i).normal(size=(3, 5, 2)) for i in range(4)]
    for i, rows in enumerate(blocks):
        log.add_block(np.arange(5 * i, 5 * i + 5), rows)
        log.compact(3)
    ticks, data = log.columns(3, 2)
    assert data.shape == (3, 20, 2)
    assert np.array_equal(data, np.concatenate(blocks, axis=1))
    assert ticks.tolist() == list(range(20))


@pytest.mark.parametrize("engine", ["python", "interpreted"])
def test_a_run_past_the_budget_gives_the_same_results(engine, monkeypatch):
    def loop(k=2.0):
        d = Diagram()
        d.add("s", Sine(1.0, 3.0, width=2))
        d.add("g", Gain(k, width=2))
        d.connect("s.y", "g.u")
        d.record("s.y", "g.y")
        return d

    plain = Simulator(loop(), base_step=0.001, engine=engine).run(20.0)
    monkeypatch.setenv("BLOCKS_RECORD_MEMORY_MB", "0.01")
    spilled = Simulator(loop(), base_step=0.001, engine=engine).run(20.0)
    for name in plain.signals:
        assert np.array_equal(plain[name], spilled[name]), name
    members = Simulator(loop(Members([1.0, 3.0])), base_step=0.001, engine=engine).run(5.0)
    assert members["g.y"].shape == (2, 5001, 2)
    np.testing.assert_array_equal(members["g.y"][1], 3.0 * members["s.y"][1])
