"""A sweep's fingerprint covers every file its diagram reads: a table, the module of a
``module:function``; a resume after one changed is refused, and so is a chunk run with it.

The reproducer: 4 members, 2 of them computed, the table edited (its values × 100), then
``--resume``: the metric read [1, 2, 300, 400], two versions of the table in one sweep.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram
from blocks.diagram_file.files_read import file_digests
from blocks.sweep.chunk import InputChanged, run_chunk
from blocks.sweep.plan import plan_sweep
from blocks.sweep.store import SweepStore, SweepStoreError

DIAGRAM = """\
base_step: 0.1
duration: 0.3
parameters:
  k: 1.0
blocks:
  table: {type: from_file, file: table.csv}
  gain: {type: gain, K: k}
  scale:
    type: function
    function: "sweep_inputs_model:scale"
    inputs: {u: 1}
    outputs: {y: 1}
connections: [table.y -> gain.u, gain.y -> scale.u]
sweep:
  parameters: {k: [1, 2, 3, 4]}
  metrics: {last: final(scale.y)}
  chunk: 1
"""
TABLE = "t,y\n0,1\n1,1\n"
MODULE = "def scale(t, u):\n    return FACTOR * u[0]\n\n\nFACTOR = 1.0\n"


@pytest.fixture
def diagram(tmp_path):
    (tmp_path / "table.csv").write_text(TABLE)
    (tmp_path / "sweep_inputs_model.py").write_text(MODULE)
    path = tmp_path / "d.yaml"
    path.write_text(DIAGRAM)
    yield path
    sys.modules.pop("sweep_inputs_model", None)


def compute(plan, store, chunks) -> None:
    for index in chunks:
        store.write(index, run_chunk(plan.tasks[index]))


def test_the_loader_lists_the_files_a_diagram_reads(diagram):
    file = load_diagram(diagram)
    folder = diagram.parent
    assert file.files == [str(folder / "table.csv"), str(folder / "sweep_inputs_model.py")]
    unrun = load_diagram(diagram, resolve_code=False)  # check: located, not imported
    assert unrun.files == file.files


def test_a_resume_after_a_table_changed_is_refused_and_names_it(diagram, tmp_path, capsys):
    plan = plan_sweep(diagram)
    store = SweepStore.create(tmp_path / "out", plan)
    compute(plan, store, [0, 1])
    assert list(store.dataset()["last"].values[:2]) == [1.0, 2.0]
    (tmp_path / "table.csv").write_text(TABLE.replace(",1", ",100"))
    again = plan_sweep(diagram)
    assert again.fingerprint != plan.fingerprint
    with pytest.raises(SweepStoreError, match=r"table\.csv changed since it was made"):
        SweepStore.open(tmp_path / "out", again)
    code = main(["sweep", str(diagram), "--out", str(tmp_path / "out"), "--resume"])
    err = capsys.readouterr().err
    assert code == 2 and "table.csv changed since it was made" in err
    assert len(err.strip().splitlines()) == 1
    # a chunk of the first plan, run after the change, refuses to mix the versions
    with pytest.raises(InputChanged, match=r"table\.csv: changed since the sweep was planned"):
        run_chunk(plan.tasks[2])
    (tmp_path / "table.csv").unlink()  # as on a worker that has no such file
    with pytest.raises(InputChanged, match=r"table\.csv: missing since the sweep was planned"):
        run_chunk(plan.tasks[2])


def test_a_change_of_a_module_the_diagram_names_changes_the_fingerprint(diagram, tmp_path):
    plan = plan_sweep(diagram)
    (tmp_path / "sweep_inputs_model.py").write_text(MODULE.replace("1.0", "100.0"))
    assert plan_sweep(diagram).fingerprint != plan.fingerprint
    (tmp_path / "sweep_inputs_model.py").write_text(MODULE)  # the same bytes: the same sweep
    assert plan_sweep(diagram).fingerprint == plan.fingerprint


def test_an_unchanged_resume_completes_the_sweep(diagram, tmp_path):
    plan = plan_sweep(diagram)
    store = SweepStore.create(tmp_path / "out", plan)
    compute(plan, store, [0, 1])
    again = plan_sweep(diagram)
    resumed = SweepStore.open(tmp_path / "out", again)
    compute(again, resumed, resumed.pending(again))
    assert np.array_equal(resumed.dataset()["last"].values, [1.0, 2.0, 3.0, 4.0])


def test_digests_read_no_fifo_and_say_what_is_not_a_file(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    data = tmp_path / "data"
    data.write_bytes(b"abc")
    found = file_digests([str(fifo), str(tmp_path / "nothere"), str(data), str(data)])
    assert found == {
        str(fifo): "not a regular file",
        str(tmp_path / "nothere"): "missing",
        str(data): "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad",
    }
