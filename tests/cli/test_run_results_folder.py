"""``blocks run`` writes its folder whole: one run's results, diagram and PNGs, nothing stale."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import pytest

from blocks import Results
from blocks.cli.main import main

DIAGRAM = """\
name: {name}
base_step: 0.01
duration: 0.2
blocks:
  source: {{type: constant, value: 1.0}}
record: [source.y]
plots:
  - {plot}
    signals: [source.y]
"""


def diagram(tmp_path: Path, name: str, plot: str) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(DIAGRAM.format(name=name, plot=plot))
    return path


def run(capsys, path: Path, out: Path, *options: str) -> tuple[int, str, str]:
    code = main(["run", str(path), "--out", str(out), *options])
    stdout, stderr = capsys.readouterr()
    return code, stdout, stderr


def listing(folder: Path) -> list[str]:
    return sorted(os.listdir(folder))


def test_pngs_of_an_earlier_diagram_do_not_remain(tmp_path, capsys):
    out = tmp_path / "out"
    assert run(capsys, diagram(tmp_path, "a", "title: Alpha"), out)[0] == 0
    assert "alpha.png" in listing(out)
    code, stdout, _ = run(capsys, diagram(tmp_path, "b", "title: Beta"), out)
    assert code == 0
    assert listing(out) == [
        "beta.png",
        "diagram.yaml",
        "metadata.json",
        "results.csv",
        "results.npz",
    ]
    assert f"wrote {out}/beta.png" in stdout
    assert Results.load(out).metadata["diagram"] == "b"
    assert listing(tmp_path) == ["a.yaml", "b.yaml", "out"]


@pytest.mark.parametrize("plot", ["title: " + "Very long title " * 40, "file: " + "f" * 400])
def test_a_very_long_plot_name_is_cut_and_the_run_succeeds(tmp_path, capsys, plot):
    out = tmp_path / "out"
    code, _, err = run(capsys, diagram(tmp_path, "long", plot), out)
    assert code == 0, err
    pngs = [name for name in listing(out) if name.endswith(".png")]
    assert len(pngs) == 1 and len(pngs[0]) == 104
    assert Results.load(out).status == "completed"


def test_a_plot_matplotlib_refuses_leaves_the_results_saved(tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = run(capsys, diagram(tmp_path, "tex", 'title: "$\\\\frac{$"'), out)
    assert code == 0
    assert err.startswith("blocks run: plots not drawn: plot 1 (frac.png): matplotlib cannot")
    assert listing(out) == ["diagram.yaml", "metadata.json", "results.csv", "results.npz"]


def test_a_folder_holding_other_files_is_refused_before_the_run(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    code, stdout, err = run(capsys, diagram(tmp_path, "a", "title: A"), out)
    assert code == 2
    assert err == (
        f"blocks run: error: --out {out}: holds 'thesis.tex', which is not a file of a run; "
        "a save replaces the folder whole, so give an empty folder or one of results\n"
    )
    assert stdout == ""
    assert listing(out) == ["thesis.tex"]


def test_a_full_disk_leaves_the_old_run_whole_and_keeps_the_new_rows_beside(
    tmp_path, capsys, monkeypatch
):
    out = tmp_path / "out"
    assert run(capsys, diagram(tmp_path, "a", "title: A"), out)[0] == 0
    before = {name: (out / name).read_bytes() for name in listing(out)}

    def full(path, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("blocks.engine.results.write_new", full)  # metadata.json: no room
    code, _, err = run(capsys, diagram(tmp_path, "b", "title: B"), out)
    assert code == 1
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("out.unsaved-")]
    assert len(kept) == 1
    assert err == (
        f"blocks run: cannot write the results into {out}/: No space left on device; "
        f"what was written is kept in {kept[0]}\n"
    )
    assert {name: (out / name).read_bytes() for name in listing(out)} == before
    assert listing(tmp_path) == ["a.yaml", "b.yaml", "out", kept[0].name]
    with np.load(kept[0] / "results.npz") as data:  # the new run's rows, as computed
        assert data["source.y"].shape == (21, 1) and np.all(data["source.y"] == 1.0)


def test_a_file_put_in_the_folder_during_the_run_keeps_the_new_run_beside(
    tmp_path, capsys, monkeypatch
):
    out = tmp_path / "out"
    original = Results.write_into

    def meanwhile(self, staging, *notes):
        (out / "notes.txt").write_text("mine")
        return original(self, staging, *notes)

    monkeypatch.setattr(Results, "write_into", meanwhile)
    code, _, err = run(capsys, diagram(tmp_path, "a", "title: A"), out)
    assert code == 1
    assert "holds 'notes.txt', which is not a file of a run" in err
    assert listing(out) == ["notes.txt"]
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("out.unsaved-")]
    assert len(kept) == 1 and f"the new run was kept in {kept[0]}" in err
    assert Results.load(kept[0]).metadata["diagram"] == "a"


def test_files_past_their_bounds_are_left_out_with_a_note(tmp_path, capsys, monkeypatch):
    """A long run's save writes no CSV and draws no plot (their cost grows with the run): it
    says so, in the command's output and in metadata.json, and says how to make them."""
    monkeypatch.setattr("blocks.engine.results_writing.MAX_CSV_BYTES", 1000)
    monkeypatch.setattr("blocks.cli.run.PLOT_MAX_ROWS", 20)
    out = tmp_path / "out"
    code, _, err = run(capsys, diagram(tmp_path, "a", "title: A"), out)
    assert code == 0
    assert err.splitlines() == [
        "blocks run: note: results.csv not written: 21 rows of 2 columns could take 0 MB, "
        f"more than the 0.001 MB a save writes; `blocks export {out} --csv` writes it",
        f"blocks run: plots not drawn: 21 rows, more than the 20 a run draws at its end; "
        f"`blocks plot {out}` draws them",
    ]
    assert listing(out) == ["diagram.yaml", "metadata.json", "results.npz"]
    assert Results.load(out).metadata["save_notes"] == [
        "results.csv not written: 21 rows of 2 columns could take 0 MB, more than the "
        "0.001 MB a save writes"
    ]


def test_a_save_short_of_memory_keeps_the_rows_and_says_what_it_left_out(
    tmp_path, capsys, monkeypatch
):
    def no_memory(*args):
        raise MemoryError

    monkeypatch.setattr("blocks.engine.results.write_csv", no_memory)
    monkeypatch.setattr("blocks.plotting.render_plots", no_memory)
    out = tmp_path / "out"
    code, _, err = run(capsys, diagram(tmp_path, "a", "title: A"), out)
    assert code == 0, err
    assert err.splitlines() == [
        "blocks run: note: results.csv not written: out of memory; "
        f"`blocks export {out} --csv` writes it",
        "blocks run: plots not drawn: out of memory",
    ]
    assert listing(out) == ["diagram.yaml", "metadata.json", "results.npz"]
    assert Results.load(out)["source.y"].shape == (21, 1)


def test_rows_that_cannot_be_mapped_are_kept_whole_beside_the_folder(tmp_path, capsys, monkeypatch):
    """Where the memory limit refuses even to map the rows (an address-space limit below the
    run's size), the rows files are finished first, so what is kept is whole."""
    from blocks.engine.results_rows import RowFile

    def refused(self, rows):
        raise OSError(errno.ENOMEM, "Cannot allocate memory")

    monkeypatch.setattr(RowFile, "mapped", refused)
    out = tmp_path / "out"
    code, stdout, err = run(capsys, diagram(tmp_path, "a", "title: A"), out)
    assert code == 1 and stdout == ""
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("out.unsaved-")]
    assert len(kept) == 1
    assert err == (
        f"blocks run: cannot write the results into {out}/: Cannot allocate memory; "
        f"what was written is kept in {kept[0]}\n"
    )
    assert sorted(os.listdir(kept[0])) == ["rows-0.npy", "time-0.npy"]
    np.testing.assert_array_equal(np.load(kept[0] / "rows-0.npy"), np.ones((21, 1)))
    assert listing(out) == []  # made empty before the run, as before


def test_plot_redraws_a_long_run_from_its_rows_files(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("blocks.engine.results.MAX_NPZ_BYTES", -1)
    monkeypatch.setattr("blocks.cli.run.PLOT_MAX_ROWS", 20)
    out = tmp_path / "out"
    assert run(capsys, diagram(tmp_path, "a", "title: A"), out)[0] == 0
    rows = {name: (out / name).read_bytes() for name in ("rows-0.npy", "time-0.npy")}
    assert "a.png" not in listing(out)
    assert main(["plot", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}/a.png\n"
    assert listing(out) == [
        "a.png",
        "diagram.yaml",
        "metadata.json",
        "results.csv",
        "rows-0.npy",
        "time-0.npy",
    ]
    assert {name: (out / name).read_bytes() for name in rows} == rows
