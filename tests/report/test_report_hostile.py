"""``blocks report`` on a results folder from anywhere: it shows what the folder holds, never
what it points to, and no file of it can hang the report or fill memory.

A folder's PNGs and its diagram's copy are read as regular files of the folder only; the
diagram file that metadata.json names is only compared with the copy. (The page's policy,
which runs no script but its own, is tested in test_report_page.py and in a browser.)
"""

from __future__ import annotations

import base64
import json
import os
import shutil
from pathlib import Path

import pytest

from blocks.report import content, report_html
from tests.report.pages import FIGURE1, run

SECRET = "SECRET-FIRST-LINE root:$6$a-password-hash:19000:0:99999:7:::"


@pytest.fixture(scope="module")
def figure1_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("figure1") / "results"
    assert run("run", FIGURE1, "--out", out, "--duration", "0.5", "--engine", "python") == 0
    return out


@pytest.fixture
def folder(figure1_run, tmp_path) -> Path:
    """A copy of the run to spoil, beside a secret file outside it."""
    (tmp_path / "secret").write_text(SECRET + "\nmore secrets\n")
    copy = tmp_path / "results"
    shutil.copytree(figure1_run, copy)
    return copy


def secret_shown(html: str) -> bool:
    """Whether the page holds the secret, as text or as the base64 of an embedded file."""
    raw = (SECRET + "\nmore secrets\n").encode()
    return any(line in html for line in ("SECRET-FIRST-LINE", "more secrets")) or (
        base64.b64encode(raw).decode()[:40] in html
    )


def set_metadata(folder: Path, **changes) -> None:
    meta = json.loads((folder / "metadata.json").read_text())
    (folder / "metadata.json").write_text(json.dumps(meta | changes))


def test_a_png_linked_out_of_the_folder_is_left_out_and_named(folder, tmp_path):
    (folder / "shadow.png").symlink_to(tmp_path / "secret")
    (folder / "environ.png").symlink_to("/proc/self/environ")
    html = report_html(folder)
    assert not secret_shown(html)
    assert f"left out: {folder}/shadow.png: is a symbolic link, which is not followed" in html
    assert f"left out: {folder}/environ.png: is a symbolic link" in html
    assert html.count("<figure><img") == len(list(folder.glob("figure*.png")))


def test_a_file_named_png_that_is_not_one_is_left_out(folder, tmp_path):
    (folder / "notes.png").write_text(SECRET)
    (folder / "sub.png").mkdir()
    html = report_html(folder)
    assert not secret_shown(html)
    assert f"left out: {folder}/notes.png: is not a PNG image" in html
    assert f"left out: {folder}/sub.png: is a folder, not a file" in html


def test_the_figures_are_capped_in_number_and_in_bytes(folder, monkeypatch):
    pngs = sorted(p.name for p in folder.glob("*.png"))
    assert len(pngs) == 3
    monkeypatch.setattr(content, "MAX_FIGURES", 2)
    html = report_html(folder)
    assert html.count("<figure><img") == 2
    assert f"left out: {folder}/{pngs[2]}: more than 2 figures" in html
    monkeypatch.setattr(content, "MAX_FIGURES", 100)
    monkeypatch.setattr(content, "MAX_FIGURES_BYTES", (folder / pngs[0]).stat().st_size)
    html = report_html(folder)
    assert html.count("<figure><img") == 1
    assert f"left out: {folder}/{pngs[1]}: the figures take more than" in html
    monkeypatch.setattr(content, "MAX_FIGURE_BYTES", 1000)
    assert f"left out: {folder}/{pngs[0]}: is " in report_html(folder)


def test_a_diagram_copy_linked_out_of_the_folder_is_not_read(folder, tmp_path):
    (folder / "diagram.yaml").unlink()
    (folder / "diagram.yaml").symlink_to(tmp_path / "secret")
    set_metadata(folder, diagram_file=None)
    html = report_html(folder)
    assert not secret_shown(html)
    assert f"No drawing: {folder}/diagram.yaml: is a symbolic link, which is not followed." in html


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_a_diagram_file_naming_an_endless_device_is_not_read(folder, device):
    """The named file is only compared with the copy, as a regular file of the copy's size:
    a device (whose size reads as 0, like an empty copy's) is never opened."""
    (folder / "diagram.yaml").write_bytes(b"")
    set_metadata(folder, diagram_file=device)
    html = report_html(folder)
    assert f"could not be drawn from {folder}/diagram.yaml" in html
    assert f"Drawn from {device}" not in html


def test_a_diagram_file_naming_a_fifo_does_not_wait_for_it(folder, tmp_path):
    fifo = tmp_path / "diagram.fifo.yaml"
    os.mkfifo(fifo)
    writer = os.open(fifo, os.O_RDWR | os.O_NONBLOCK)  # a reader would get bytes, not block
    try:
        os.write(writer, (folder / "diagram.yaml").read_bytes()[:1000])
        (folder / "diagram.yaml").write_bytes((folder / "diagram.yaml").read_bytes()[:1000])
        set_metadata(folder, diagram_file=str(fifo))
        html = report_html(folder)
        reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
        try:
            assert len(os.read(reader, 5000)) == 1000  # nobody read the pipe
        finally:
            os.close(reader)
    finally:
        os.close(writer)
    assert f"Drawn from {fifo}" not in html


def test_the_diagram_file_is_drawn_from_where_it_is_when_it_still_holds_the_copy(folder):
    assert json.loads((folder / "metadata.json").read_text())["diagram_file"] == str(FIGURE1)
    assert f"Drawn from {FIGURE1}." in report_html(folder)
    set_metadata(folder, diagram_file=str(folder.parent / "secret"))  # another file: the copy
    assert f"Drawn from {folder}/diagram.yaml." in report_html(folder)


def test_the_command_refuses_a_results_file_that_is_a_link_in_one_line(folder, tmp_path, capsys):
    (folder / "results.npz").rename(tmp_path / "elsewhere.npz")
    (folder / "results.npz").symlink_to(tmp_path / "elsewhere.npz")
    assert run("report", folder) == 2
    err = capsys.readouterr().err
    assert err == (
        f"blocks report: error: {folder}/results.npz: is a symbolic link, which is not followed\n"
    )
    assert not (folder / "report.html").exists()


def test_a_file_the_diagram_copy_reads_is_not_quoted_on_the_page(folder, tmp_path):
    """A block that reads a file when built (from_file) may quote it when it fails: the page
    says which block could not be built, not why (the file is whatever the sender linked)."""
    (folder / "diagram.yaml").write_text(
        "name: leak\nbase_step: 0.01\nduration: 1\n"
        "blocks:\n  src: {type: from_file, file: table.csv}\nconnections: []\n"
    )
    (folder / "table.csv").symlink_to(tmp_path / "secret")
    set_metadata(folder, diagram_file=None)
    html = report_html(folder)
    assert not secret_shown(html)
    assert f"could not be drawn from {folder}/diagram.yaml: {folder}/diagram.yaml:5:" in html
    assert "block &#x27;src&#x27; cannot be built (why is not shown here" in html
    # What is wrong in the copy's own text is said in full.
    (folder / "diagram.yaml").write_text("blocks: [\n")
    assert "could not be drawn from" in report_html(folder)
    assert "block &#x27;" not in report_html(folder).split("could not be drawn from")[1][:300]
