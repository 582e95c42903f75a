"""Rows files: a run's rows streamed to .npy files as it goes, finished in place, read back mapped.

The save of a run that streamed its rows is a header fix-up: these tests bound
what is left to write by counts (rows, bytes), check that nothing is lost or
doubled whatever interrupts the writing, and that a folder in the rows layout
is read as untrusted input, like a results.npz.
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import numpy as np
import pytest

from blocks import Diagram, Members, Results, Simulator
from blocks.engine import record_log, results_rows, results_writing
from blocks.engine.record_log import RecordLog
from blocks.engine.results import ResultsFileError, replacing
from blocks.engine.results_rows import HEADER_BYTES, RowFile, RowStream
from blocks.errors import SimulationError
from blocks.library import Constant, Gain, Sine


def loop(k: float | Members = 2.0, slow_dt: float | None = None) -> Diagram:
    """A sine through a gain, both recorded; with ``slow_dt``, the gain also at its own rate."""
    d = Diagram("loop")
    d.add("s", Sine(1.0, 3.0, width=2))
    d.add("g", Gain(k, width=2))
    d.connect("s.y", "g.u")
    d.record("s.y", "g.y")
    if slow_dt is not None:
        d.record("g.y", recorder="slow", period=slow_dt)
    return d


@pytest.fixture
def rows_layout(monkeypatch):
    """Saves keep the rows files and write no CSV, whatever the size (a "long" run)."""
    monkeypatch.setattr("blocks.engine.results.MAX_NPZ_BYTES", -1)
    monkeypatch.setattr(results_writing, "MAX_CSV_BYTES", -1)


def streamed(diagram: Diagram, duration: float, folder: Path, **options) -> Results:
    """A run that streams its rows into ``folder``, saved there as ``blocks run`` saves it."""
    with replacing(folder) as staging:
        results = Simulator(diagram, base_step=0.001, **options).run(duration, stream_to=staging)
        results.write_into(staging, [])
    return results


def same(a: Results, b: Results) -> None:
    assert a.signals.keys() == b.signals.keys()
    np.testing.assert_array_equal(a.t, b.t)
    for name in a.signals:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
        np.testing.assert_array_equal(a.times[name], b.times[name], err_msg=name)


# -- writing ------------------------------------------------------------------------------------


def test_a_rows_file_is_a_npy_file_whose_header_is_finished_in_place(tmp_path):
    stream = RowStream.create(tmp_path, 0, (3,))
    expected = np.zeros((0, 3))
    for chunk in range(5):
        rows = np.arange(chunk * 30, chunk * 30 + 30, dtype=float).reshape(10, 3)
        stream.append(np.arange(10) * 0.5 + chunk, rows, last_tick=10 * chunk + 9)
        expected = np.concatenate([expected, rows])
        stream.finish()
        loaded = np.load(tmp_path / "rows-0.npy")
        np.testing.assert_array_equal(loaded, expected)
        assert (tmp_path / "rows-0.npy").stat().st_size == HEADER_BYTES + expected.nbytes
        assert np.load(tmp_path / "time-0.npy").shape == (10 * (chunk + 1),)


def test_members_rows_are_stored_tick_major_and_come_back_member_first(tmp_path):
    stream = RowStream.create(tmp_path, 0, (3, 2))
    blocks = [np.random.default_rng(i).normal(size=(3, 5, 2)) for i in range(4)]
    for i, rows in enumerate(blocks):
        stream.append(np.arange(5 * i, 5 * i + 5) * 0.1, rows, last_tick=5 * i + 4)
    stream.finish()
    t, rows = stream.arrays()
    np.testing.assert_array_equal(rows, np.concatenate(blocks, axis=1))
    assert np.load(tmp_path / "rows-0.npy").shape == (20, 3, 2)
    assert t.shape == (20,)


def test_the_final_flush_is_bounded_whatever_the_length(tmp_path, monkeypatch):
    """The files are flushed every SYNC_BYTES, so the save's flush is at most that much more
    than the last chunk, for a run of any length; a longer run only flushes more often."""
    monkeypatch.setattr(results_rows, "SYNC_BYTES", 4096)
    synced = []
    real = os.fdatasync
    monkeypatch.setattr(os, "fdatasync", lambda fd: (synced.append(fd), real(fd)))
    stream = RowStream.create(tmp_path, 0, (1,))
    chunk = np.ones((100, 1))
    for i in range(1000):
        stream.append(np.arange(100.0), chunk, last_tick=100 * i + 99)
        for file in (stream.time_file, stream.rows_file):  # each: one write past the bound
            assert file.unsynced < 4096 + chunk.nbytes + HEADER_BYTES
    assert len(synced) >= 1000 * 2 * chunk.nbytes // (4096 + chunk.nbytes)


def test_an_interrupted_compaction_neither_loses_nor_doubles_rows(tmp_path, monkeypatch):
    """A signal can land between any two steps: after a block is written but before the log
    forgets it, or between its time file and its rows file."""
    log = RecordLog(step=0.5, stream=RowStream.create(tmp_path, 0, (2,)))
    expected = []
    k = 0

    def add(n):
        nonlocal k
        for _ in range(n):
            log.append((k, float(k), -float(k)))
            expected.append((k * 0.5, float(k), -float(k)))
            k += 1

    add(10)
    log.compact(None)
    add(10)
    real_write = RecordLog._write

    def written_then_interrupted(self, ticks, rows):
        real_write(self, ticks, rows)
        raise KeyboardInterrupt

    monkeypatch.setattr(RecordLog, "_write", written_then_interrupted)
    with pytest.raises(KeyboardInterrupt):
        log.compact(None)
    monkeypatch.setattr(RecordLog, "_write", real_write)
    add(10)
    rows_file = log.stream.rows_file
    real_rows = RowFile.write_rows

    def cut_between_the_two_files(self, start, rows):
        if self is rows_file:
            real_rows(self, start, rows[: len(rows) // 2])  # half a block, then the signal
            raise KeyboardInterrupt
        real_rows(self, start, rows)

    monkeypatch.setattr(RowFile, "write_rows", cut_between_the_two_files)
    with pytest.raises(KeyboardInterrupt):
        log.compact(None)
    monkeypatch.setattr(RowFile, "write_rows", real_rows)
    t, data = log.columns(None, 2)
    np.testing.assert_array_equal(np.column_stack([t, data]), np.asarray(expected))
    assert len(log) == 30
    np.testing.assert_array_equal(np.load(tmp_path / "rows-0.npy"), np.asarray(expected)[:, 1:])


@pytest.mark.parametrize("engine", ["python", "interpreted"])
def test_a_streamed_run_keeps_nothing_in_memory_and_gives_the_same_results(
    engine, tmp_path, monkeypatch, rows_layout
):
    plain = Simulator(loop(), base_step=0.001, engine=engine).run(20.0)
    held = []
    real = RecordLog.compact

    def compact(self, members):
        real(self, members)
        held.append(sum(len(p) if isinstance(p, list) else p[1].nbytes for p in self._pieces))

    monkeypatch.setattr(RecordLog, "compact", compact)
    folder = tmp_path / "out"
    same(streamed(loop(), 20.0, folder, engine=engine), plain)
    assert len(held) >= 10 and max(held) == 0  # every chunk went to disk
    same(Results.load(folder), plain)
    assert sorted(os.listdir(folder)) == ["metadata.json", "rows-0.npy", "time-0.npy"]


def test_members_and_two_time_bases_stream_and_load_back(tmp_path, rows_layout):
    plain = Simulator(loop(Members([1.0, 3.0]), slow_dt=0.01), base_step=0.001).run(2.0)
    folder = tmp_path / "out"
    streamed(loop(Members([1.0, 3.0]), slow_dt=0.01), 2.0, folder)
    back = Results.load(folder)
    same(back, plain)
    assert back.members == 2 and back["g.y"].shape == (2, 2001, 2)
    assert back["slow.g.y"].shape == (2, 201, 2)
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["row_files"] == [[["s.y", 2], ["g.y", 2]], [["slow.g.y", 2]]]
    assert sorted(os.listdir(folder)) == [
        "metadata.json",
        "rows-0.npy",
        "rows-1.npy",
        "time-0.npy",
        "time-1.npy",
    ]


def test_results_in_memory_past_the_npz_bound_are_saved_as_rows_files(tmp_path, rows_layout):
    diagram = loop(Members([1.0, 3.0]), slow_dt=0.01)
    results = Simulator(diagram, base_step=0.001).run(2.0)
    results.save(tmp_path / "out")
    same(Results.load(tmp_path / "out"), results)
    assert not (tmp_path / "out" / "results.npz").exists()


def test_a_small_streamed_run_is_gathered_into_results_npz(tmp_path):
    folder = tmp_path / "out"
    results = streamed(loop(slow_dt=0.01), 1.0, folder)
    assert sorted(os.listdir(folder)) == ["metadata.json", "results.csv", "results.npz"]
    same(Results.load(folder), results)
    assert "row_files" not in json.loads((folder / "metadata.json").read_text())


def test_a_full_disk_stops_the_run_and_keeps_the_rows_written_before(tmp_path, monkeypatch):
    plain = Simulator(loop(), base_step=0.001).run(20.0)
    real = os.pwrite
    budget = {"bytes": 200_000}

    def pwrite(fd, data, offset):  # a disk with room for 200 kB more: rewrites in place pass
        grows = max(0, offset + len(data) - os.fstat(fd).st_size)
        if grows > budget["bytes"]:
            raise OSError(errno.ENOSPC, "No space left on device")
        budget["bytes"] -= grows
        return real(fd, data, offset)

    with replacing(tmp_path / "out") as staging:
        monkeypatch.setattr(os, "pwrite", pwrite)
        with pytest.raises(SimulationError, match="the recorded rows cannot be written") as caught:
            Simulator(loop(), base_step=0.001).run(20.0, stream_to=staging)
        monkeypatch.setattr(os, "pwrite", real)
        results = caught.value.results
        assert results.status == "failed"
        n = len(results.t)
        assert 0 < n < len(plain.t)
        for name in plain.signals:  # the rows before the full disk, each as computed
            np.testing.assert_array_equal(results[name], plain[name][:n])
        assert np.load(staging / "rows-0.npy").shape == (n, 4)  # finished: header says n
        results.write_into(staging, [])
    assert Results.load(tmp_path / "out").status == "failed"


# -- the CSV bound ------------------------------------------------------------------------------


def test_the_csv_is_left_out_past_its_bound_judged_on_shapes(monkeypatch):
    t = np.arange(1000.0)
    signals = {"a.y": np.zeros((1000, 3))}
    times = {"a.y": t}
    header = 2 + 3 * (len("a.y") + 16)
    worst = 1000 * 4 * results_writing.CSV_NUMBER_BYTES + header
    monkeypatch.setattr(results_writing, "MAX_CSV_BYTES", worst)
    assert results_writing.csv_too_big(t, signals, times) is None
    monkeypatch.setattr(results_writing, "MAX_CSV_BYTES", worst - 1)
    assert results_writing.csv_too_big(t, signals, times).startswith(
        "results.csv not written: 1000 rows of 4 columns could take 0 MB"
    )


def test_no_number_takes_more_csv_bytes_than_the_bound_assumes():
    extremes = [-2.2250738585072014e-308, -1.7976931348623157e308, -5e-324, -0.1 / 3, np.nan]
    t = np.asarray(extremes)
    text = results_writing.csv_text(t, {"x.y": t[:, None]}, {"x.y": t}, None)
    for line in text.splitlines()[1:]:
        assert len(line) + 1 <= 2 * results_writing.CSV_NUMBER_BYTES


def test_a_save_past_the_csv_bound_says_so_in_the_metadata(tmp_path, monkeypatch):
    monkeypatch.setattr(results_writing, "MAX_CSV_BYTES", 1000)
    results = Simulator(loop(), base_step=0.001).run(1.0)
    notes: list[str] = []
    with replacing(tmp_path / "out") as staging:
        results.write_into(staging, notes)
    assert sorted(os.listdir(tmp_path / "out")) == ["metadata.json", "results.npz"]
    meta = json.loads((tmp_path / "out" / "metadata.json").read_text())
    assert (
        meta["save_notes"]
        == notes
        == [
            "results.csv not written: 1001 rows of 5 columns could take 0 MB, more than the "
            "0.001 MB a save writes"
        ]
    )


def test_a_csv_the_memory_cannot_take_is_left_out_with_a_note(tmp_path, monkeypatch):
    def no_memory(*args):
        raise MemoryError

    monkeypatch.setattr("blocks.engine.results.write_csv", no_memory)
    results = Simulator(loop(), base_step=0.001).run(0.1)
    notes: list[str] = []
    with replacing(tmp_path / "out") as staging:
        results.write_into(staging, notes)
    assert notes == ["results.csv not written: out of memory"]
    same(Results.load(tmp_path / "out"), results)
    with pytest.raises(MemoryError), replacing(tmp_path / "other") as staging:
        results.write_into(staging)  # without a notes list (Results.save): it raises


# -- reading ------------------------------------------------------------------------------------


@pytest.fixture
def long_run(tmp_path, rows_layout) -> Path:
    d = Diagram("long")
    d.add("c", Constant([1.0, 2.0]))
    d.record("c.y")
    folder = tmp_path / "results"
    streamed(d, 0.1, folder)
    return folder


def refused(folder: Path, match: str) -> str:
    with pytest.raises(ResultsFileError, match=match) as caught:
        Results.load(folder)
    message = str(caught.value)
    assert "\n" not in message
    return message


def test_a_rows_folder_loads_as_memory_maps(long_run):
    back = Results.load(long_run)
    assert isinstance(back["c.y"].base, np.memmap) or isinstance(back["c.y"], np.memmap)
    np.testing.assert_array_equal(back["c.y"], np.tile([1.0, 2.0], (101, 1)))
    back["c.y"][0, 0] = 5.0  # copy on write: the file is not changed
    assert Results.load(long_run)["c.y"][0, 0] == 1.0


def test_a_symlinked_rows_file_is_not_followed(long_run, tmp_path):
    outside = tmp_path / "elsewhere.npy"
    os.rename(long_run / "rows-0.npy", outside)
    os.symlink(outside, long_run / "rows-0.npy")
    refused(long_run, "rows-0.npy: is a symbolic link, which is not followed")


def test_a_fifo_is_not_read(long_run):
    (long_run / "time-0.npy").unlink()
    os.mkfifo(long_run / "time-0.npy")
    refused(long_run, r"time-0.npy: is a FIFO \(named pipe\), not a file; it is not read")


def test_a_header_that_disagrees_with_the_size_is_refused(long_run):
    path = long_run / "rows-0.npy"
    data = bytearray(path.read_bytes())
    header = results_rows.npy_header((10**9, 2))
    path.write_bytes(header + data[HEADER_BYTES:])
    refused(long_run, r"rows-0.npy: declares shape \(1000000000, 2\), which does not match")


@pytest.mark.parametrize(
    "array", [np.zeros((101, 2), dtype=np.int64), np.zeros((101, 2), dtype=object)]
)
def test_rows_that_are_not_float64_are_refused(long_run, array):
    with open(long_run / "rows-0.npy", "wb") as f:
        np.lib.format.write_array(f, array, allow_pickle=True)
    refused(long_run, "rows-0.npy: (holds|is not)")


def test_rows_of_another_shape_than_the_metadata_says_are_refused(long_run):
    np.save(long_run / "rows-0.npy", np.zeros((101, 3)))
    refused(long_run, r"rows-0.npy: has shape \(101, 3\); time-0.npy and .* say \(101, 2\)")


def test_a_missing_rows_file_is_named(long_run):
    (long_run / "time-0.npy").unlink()
    refused(long_run, "time-0.npy: no such file")


@pytest.mark.parametrize(
    ("manifest", "match"),
    [
        ("x", "row_files: expected a list of the signals of each rows file, got the string"),
        ([], "row_files: expected a list"),
        ([{"c.y": 2}], r"row_files\[0\]: expected a list of \[name, width\], got an object"),
        ([[["c.y", "2"]]], r"row_files\[0\]\[0\]: expected \[name, width\]"),
        ([[["c.y", 0]]], r"row_files\[0\]\[0\]: expected \[name, width\]"),
        ([[["c.y", True]]], r"row_files\[0\]\[0\]: expected \[name, width\]"),
        ([[["t", 2]]], r"row_files\[0\]\[0\]: the signal name 't' is taken"),
        ([[["c.y", 1], ["c.y", 1]]], r"row_files\[0\]\[1\]: the signal name 'c.y' is taken"),
        ([[["c.y", 2]]] * 6000, "names 12000 files, more than the cap of 10000 arrays"),
    ],
)
def test_a_manifest_not_of_its_shape_is_refused(long_run, manifest, match):
    path = long_run / "metadata.json"
    meta = json.loads(path.read_text())
    path.write_text(json.dumps(meta | {"row_files": manifest}))
    message = refused(long_run, match)
    assert message.startswith(f"{path}: ")


def test_a_folder_with_a_results_npz_reads_it_as_before(long_run, tmp_path):
    """Folders written before rows files existed hold results.npz, and so does any run small
    enough: results.npz is read whenever it is there."""
    np.savez(long_run / "results.npz", t=np.arange(3.0), **{"c.y": np.full((3, 2), 7.0)})
    back = Results.load(long_run)
    assert back["c.y"].shape == (3, 2) and np.all(back["c.y"] == 7.0)


def test_a_folder_as_earlier_versions_wrote_it_loads(tmp_path):
    folder = tmp_path / "old"
    folder.mkdir()
    t = np.arange(5) * 0.1
    np.savez(
        folder / "results.npz",
        t=t,
        **{"a.y": np.ones((2, 5, 1)), "b.y": np.zeros((2, 3, 2)), "t@b.y": t[::2]},
    )
    (folder / "metadata.json").write_text(json.dumps({"diagram": "old", "members": 2}))
    (folder / "results.csv").write_text("t,a.y[0][0],a.y[1][0]\n")
    back = Results.load(folder)
    assert back.members == 2 and back["b.y"].shape == (2, 3, 2)
    np.testing.assert_array_equal(back.times["b.y"], t[::2])


def test_record_log_budget_spill_uses_anonymous_rows_files(monkeypatch):
    """The in-memory log of the Python API spills into the same files, unnamed."""
    monkeypatch.setattr(record_log, "DEFAULT_BUDGET", 0)
    log = RecordLog(step=0.1)
    for k in range(5):
        log.append((k, float(k)))
    log.compact(None)
    assert log.stream is not None and log.stream.rows == 5
    t, data = log.columns(None, 1)
    np.testing.assert_array_equal(t, np.arange(5) * 0.1)
    np.testing.assert_array_equal(data[:, 0], np.arange(5.0))
