"""Results are numpy arrays named block.port, saved atomically as npz, CSV and metadata."""

import csv
import json

import numpy as np

from blocks import Diagram, Members, Results, Simulator
from blocks.library import Gain, Sine

from .helpers import Clock


def small() -> Diagram:
    d = Diagram("small")
    d.add("s", Sine(width=2))
    d.add("g", Gain(2.0, width=2))
    d.connect("s.y", "g.u")
    d.record("s.y", "g.y")
    return d


def test_save_and_load_round_trip(tmp_path):
    r = Simulator(small(), base_step=0.01).run(1.0, metadata={"parameters": {"a": 1}})
    paths = r.save(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "metadata.json",
        "results.csv",
        "results.npz",
    ]
    assert set(paths) == {"npz", "csv", "metadata"}
    back = Results.load(tmp_path)
    assert np.array_equal(back.t, r.t)
    assert np.array_equal(back["g.y"], r["g.y"])
    with np.load(tmp_path / "results.npz") as data:
        assert sorted(data.files) == ["g.y", "s.y", "t"]
    meta = json.loads((tmp_path / "metadata.json").read_text())
    assert meta["diagram"] == "small"
    assert len(meta["diagram_sha256"]) == 64
    assert meta["parameters"] == {"a": 1}
    assert meta["status"] == "completed"
    assert {"python", "numpy", "control", "scipy", "fmpy"} <= set(meta["versions"])
    assert meta["wall_time_s"] > 0
    rows = list(csv.reader((tmp_path / "results.csv").open()))
    assert rows[0] == ["t", "s.y[0]", "s.y[1]", "g.y[0]", "g.y[1]"]
    assert len(rows) == 1 + len(r.t)
    assert float(rows[-1][3]) == r["g.y"][-1, 0]


def test_no_temporary_files_are_left_and_old_files_are_replaced(tmp_path):
    r = Simulator(small(), base_step=0.01).run(0.1)
    r.save(tmp_path)
    r.save(tmp_path)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_fingerprint_changes_with_parameters():
    a = small()
    b = small()
    assert a.fingerprint() == b.fingerprint()
    b.blocks["g"].K = 3.0
    assert a.fingerprint() != b.fingerprint()


def test_member_results_in_csv(tmp_path):
    d = Diagram()
    d.add("g", Gain(Members([1.0, 2.0])))
    d.add("c", Clock())
    d.connect("c.t", "g.u")
    d.record("g.y")
    r = Simulator(d, base_step=0.5).run(1.0)
    r.save(tmp_path)
    header = next(csv.reader((tmp_path / "results.csv").open()))
    assert header == ["t", "g.y[0][0]", "g.y[1][0]"]
    assert r["g.y"][:, :, 0].tolist() == [[0.0, 0.5, 1.0], [0.0, 1.0, 2.0]]


def test_signals_on_another_time_base_keep_their_own_time(tmp_path):
    d = Diagram()
    d.add("c", Clock())
    d.record("c.t")
    d.record("c.t", recorder="slow", period=0.5)
    r = Simulator(d, base_step=0.1).run(1.0)
    assert r["slow.c.t"][:, 0].tolist() == [0.0, 0.5, 1.0]
    r.save(tmp_path)
    back = Results.load(tmp_path)
    assert back.times["slow.c.t"].tolist() == [0.0, 0.5, 1.0]


def test_result_files_get_the_usual_permissions(tmp_path):
    import os

    Simulator(small(), base_step=0.1).run(0.2).save(tmp_path)
    mask = os.umask(0)
    os.umask(mask)
    for p in tmp_path.iterdir():
        assert p.stat().st_mode & 0o777 == 0o666 & ~mask
