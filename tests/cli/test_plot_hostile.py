"""``blocks plot`` on results from anywhere: one located line, exit 2, no path from a file."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from blocks.cli.main import main

PID = Path(__file__).resolve().parents[2] / "diagrams" / "pid_multirate.yaml"


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("pid") / "results"
    assert main(["run", str(PID), "--out", str(folder), "--duration", "0.2", "--no-plots"]) == 0
    return folder


@pytest.fixture
def copy(results, tmp_path) -> Path:
    """A copy of the results, three levels down in a sandbox, for a test to spoil."""
    folder = tmp_path / "sandbox" / "a" / "results"
    shutil.copytree(results, folder)
    return folder


def every_file(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def plot(capsys, *argv) -> tuple[int, str]:
    code = main(["plot", *map(str, argv)])
    return code, capsys.readouterr().err


def spoil(folder: Path, change) -> None:
    meta = json.loads((folder / "metadata.json").read_text())
    change(meta)
    (folder / "metadata.json").write_text(json.dumps(meta))


@pytest.mark.parametrize("file", ["../../escaped", "/tmp/blocks-escaped", "..", "a/../../b"])
def test_plot_file_names_in_metadata_are_never_paths(copy, capsys, tmp_path, file):
    def change(meta):
        meta["plots"][0]["file"] = file

    spoil(copy, change)
    before = every_file(tmp_path)
    code, err = plot(capsys, copy)
    assert code == 0, err
    written = every_file(tmp_path) - before
    assert written and all(w.startswith("sandbox/a/results/") for w in written), written
    assert not Path("/tmp/blocks-escaped.png").exists()
    assert all("/" not in name[len("sandbox/a/results/") :] for name in written)


def test_out_gets_only_made_up_names(copy, capsys, tmp_path):
    spoil(copy, lambda meta: meta["plots"][0].update(file="../../../out-escape"))
    code, err = plot(capsys, copy, "--out", tmp_path / "png")
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["png", "sandbox"]
    assert [p.name for p in (tmp_path / "png").iterdir()] == ["out-escape.png"]


def test_redrawing_in_place_leaves_one_run_and_nothing_beside_it(copy, capsys):
    (copy / "stale_plot_of_another_diagram.png").write_bytes(b"old")
    code, err = plot(capsys, copy)
    assert code == 0, err
    assert sorted(p.name for p in copy.parent.iterdir()) == ["results"]
    assert sorted(p.name for p in copy.iterdir()) == [
        "diagram.yaml",
        "metadata.json",
        "results.csv",
        "results.npz",
        "step_response.png",
    ]


def set_path(path: tuple, value):
    def change(meta):
        target = meta
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value

    return change


AXES = ("plots", 0, "axes", 0)

MALFORMED = [
    (set_path(("plots",), 5), "plots: expected a list, got the number 5"),
    (set_path(("plots",), [5]), "plots[0]: expected an object, got the number 5"),
    (set_path(("plots", 0, "axes"), None), "plots[0].axes: expected a list, got null"),
    (set_path(("plots", 0, "axes"), []), "plots[0].axes: is empty"),
    (set_path(("plots", 0, "file"), 3), "plots[0].file: expected a string, got the number 3"),
    (set_path(("plots", 0, "title"), {"a": 1}), "plots[0].title: expected a string, got an"),
    (set_path((*AXES, "signals"), "plant.y"), "plots[0].axes[0].signals: expected a list"),
    (set_path((*AXES, "signals", 0), ["x"]), "plots[0].axes[0].signals[0]: expected an object"),
    (set_path((*AXES, "signals", 0, "name"), 3), "signals[0].name: expected a signal name"),
    (set_path((*AXES, "signals", 0, "component"), -1), "signals[0].component: expected null"),
    (set_path((*AXES, "signals", 0, "component"), True), "signals[0].component: expected null"),
    (set_path((*AXES, "hlines", 0, "value"), "1"), "hlines[0].value: expected a number"),
    (set_path((*AXES, "ylabel"), "y" * 5000), "ylabel: is 5000 characters long, more than"),
    (set_path((*AXES, "x"), {"name": "plant.y", "component": "0"}), "x.component: expected"),
    (set_path(("plots",), [{"axes": [{"signals": []}]}] * 1000), "plots: has 1000 entries"),
    (set_path((*AXES, "signals", 0, "name"), "nothing.y"), "'nothing.y', which was not recorded"),
    (set_path((*AXES, "signals", 0, "component"), 7), "component [7] does not exist"),
    (set_path(("members",), "two"), "members: expected a positive integer or null"),
    (set_path(("status",), ["done"]), "status: expected a string, got a list"),
    (set_path((*AXES, "ylabel"), r"$\frac{$"), "matplotlib cannot draw it"),
]


@pytest.mark.parametrize(("change", "message"), MALFORMED, ids=[m for _, m in MALFORMED])
def test_malformed_metadata_is_one_located_line_and_exit_2(copy, capsys, change, message):
    spoil(copy, change)
    before = every_file(copy.parent)
    code, err = plot(capsys, copy)
    assert code == 2
    assert err.startswith("blocks plot: error: ") and err.count("\n") == 1, err
    assert message in err
    assert str(copy) in err or "plot 1 (" in err
    assert every_file(copy.parent) == before  # nothing drawn, nothing left beside


def test_a_deeply_nested_or_huge_metadata_is_refused(copy, capsys):
    (copy / "metadata.json").write_text("[" * 200_000 + "]" * 200_000)
    code, err = plot(capsys, copy)
    assert (code, err) == (2, f"blocks plot: error: {copy}/metadata.json: is nested too deeply\n")
    (copy / "metadata.json").write_bytes(b" " * (17 << 20))
    code, err = plot(capsys, copy)
    assert code == 2
    assert err.endswith("metadata.json: is 17 MiB, more than the cap of 16 MiB\n")


def test_a_zip_bomb_is_refused_before_it_inflates(copy, capsys):
    from tests.engine.test_results_reading import bomb_npz

    bomb_npz(copy / "results.npz", declared=int(4.5 * 2**30), payload=b"\0" * 100)
    code, err = plot(capsys, copy)
    assert (code, err) == (
        2,
        f"blocks plot: error: {copy}/results.npz: array 'c.y.npy' inflates to 4.5 GiB, "
        "more than the cap of 1 GiB per array\n",
    )


def test_redrawing_the_current_folder_writes_the_pngs_into_it(copy, capsys, monkeypatch):
    """The current folder cannot be swapped: its PNGs are written one by one instead."""
    monkeypatch.chdir(copy)
    code, err = plot(capsys, ".")
    assert code == 0, err
    assert (copy / "step_response.png").is_file()
    assert sorted(p.name for p in copy.parent.iterdir()) == ["results"]


# -- the folder's files are regular files of it (blocks/engine/untrusted_files.py) -----------


def test_a_results_file_linked_out_of_the_folder_is_refused_and_not_shown(copy, capsys, tmp_path):
    secret = tmp_path / "secret.npz"
    secret.write_bytes((copy / "results.npz").read_bytes())
    (copy / "results.npz").unlink()
    (copy / "results.npz").symlink_to(secret)
    before = every_file(tmp_path)
    code, err = plot(capsys, copy)
    assert (code, err) == (
        2,
        f"blocks plot: error: {copy}/results.npz: is a symbolic link, which is not followed; "
        "give a folder written by `blocks run`\n",
    )
    assert every_file(tmp_path) == before


def test_a_run_file_that_is_a_link_is_not_carried_into_the_redrawn_folder(copy, capsys, tmp_path):
    """Redrawn in place, the run's files are linked into the new folder: none may be a link."""
    (tmp_path / "elsewhere.yaml").write_text("name: elsewhere\n")
    (copy / "diagram.yaml").unlink()
    (copy / "diagram.yaml").symlink_to(tmp_path / "elsewhere.yaml")
    code, err = plot(capsys, copy)
    assert code == 2 and "diagram.yaml: is a symbolic link" in err and err.count("\n") == 1


def test_metadata_that_is_a_fifo_is_refused_and_nothing_waits(copy, capsys):
    import os

    (copy / "metadata.json").unlink()
    os.mkfifo(copy / "metadata.json")
    writer = os.open(copy / "metadata.json", os.O_RDWR | os.O_NONBLOCK)  # a reader gets bytes
    try:
        os.write(writer, json.dumps({"plots": []}).encode())
        code, err = plot(capsys, copy)
    finally:
        os.close(writer)
    assert code == 2 and "metadata.json: is a FIFO (named pipe), not a file" in err


def test_a_missing_folder_is_one_line(capsys, tmp_path):
    code, err = plot(capsys, tmp_path / "nowhere")
    assert (code, err) == (
        2,
        f"blocks plot: error: {tmp_path}/nowhere: no such folder; "
        "give a folder written by `blocks run`\n",
    )


def deflated_npz(path: Path, samples: int) -> None:
    """A results.npz of ``t`` and ``c.y`` (zeros, ``samples`` rows), deflated: a few hundred
    kB that inflate to 16 bytes a row, as small files that plot as big runs come."""
    import zipfile

    from numpy.lib import format as npy

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, shape in (("t", (samples,)), ("c.y", (samples, 1))):
            with archive.open(f"{name}.npy", "w", force_zip64=True) as f:
                npy.write_array_header_1_0(
                    f, {"descr": "<f8", "fortran_order": False, "shape": shape}
                )
                zeros = bytes(1 << 20)
                left = 8 * samples
                while left:
                    f.write(zeros[: min(left, len(zeros))])
                    left -= min(left, len(zeros))


def test_a_small_file_of_many_samples_plots_within_the_memory_of_its_samples(
    tmp_path, capsys, monkeypatch
):
    """A 1.2 MB npz of 80 million rows took `blocks plot` to 5.4 GB: matplotlib keeps and
    strokes every sample. A figure is drawn through each curve's envelope instead, so the
    plot costs little beyond the samples read (numpy's and matplotlib's arrays are traced)."""
    import tracemalloc

    from blocks.curve_envelope import COLUMNS

    folder = tmp_path / "results"
    folder.mkdir()
    samples = 5_000_000
    deflated_npz(folder / "results.npz", samples)
    plots = [{"title": "y", "axes": [{"signals": [{"name": "c.y"}]}]}]
    (folder / "metadata.json").write_text(json.dumps({"plots": plots}))
    assert (folder / "results.npz").stat().st_size < 200_000
    from matplotlib.axes import Axes

    drawn: list[int] = []
    original = Axes.plot

    def counted(self, x, y, *args, **kwargs):
        drawn.append(len(x))
        return original(self, x, y, *args, **kwargs)

    monkeypatch.setattr(Axes, "plot", counted)
    tracemalloc.start()
    try:
        code, err = plot(capsys, folder, "--out", tmp_path / "png")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert code == 0, err
    assert (tmp_path / "png" / "y.png").stat().st_size > 1000
    assert drawn and max(drawn) <= 4 * COLUMNS
    samples_bytes = 2 * 8 * samples  # 80 MB; drawn whole, matplotlib's arrays add 160 MB more
    assert samples_bytes <= peak < samples_bytes + (48 << 20), peak
