"""Output paths a user gets wrong: a clear one-line error, exit 2, no traceback, nothing run."""

from __future__ import annotations

from pathlib import Path

import pytest

from blocks.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
PID = ROOT / "diagrams" / "pid_multirate.yaml"


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    path = tmp_path / "notes.txt"
    path.write_text("not a folder\n")
    return path


def test_run_out_pointing_at_a_file(capsys, a_file):
    code, out, err = run_cli(capsys, "run", PID, "--out", a_file, "--duration", "0.1")
    assert code == 2
    assert err.strip() == f"blocks run: error: --out {a_file}: it is a file, not a folder"
    assert "completed" not in out  # refused before the run, not after it
    assert a_file.read_text() == "not a folder\n"


def test_run_out_inside_a_file(capsys, a_file):
    target = a_file / "sub"
    code, _, err = run_cli(capsys, "run", PID, "--out", target, "--duration", "0.1")
    assert code == 2
    assert err.strip() == f"blocks run: error: --out {target}: {a_file} is a file, not a folder"


def test_run_out_that_cannot_be_made(capsys, tmp_path, monkeypatch):
    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "mkdir", refuse)
    target = tmp_path / "new"
    code, _, err = run_cli(capsys, "run", PID, "--out", target, "--duration", "0.1")
    assert code == 2
    assert err.strip() == (
        f"blocks run: error: --out {target}: cannot make the folder {target}: Permission denied"
    )


def test_run_out_that_is_not_writable(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr("blocks.cli.common.os.access", lambda path, mode: False)
    code, _, err = run_cli(capsys, "run", PID, "--out", tmp_path, "--duration", "0.1")
    assert code == 2
    assert (
        err.strip() == f"blocks run: error: --out {tmp_path}: the folder {tmp_path} is not writable"
    )


def test_run_makes_a_missing_out_folder(capsys, tmp_path):
    target = tmp_path / "a" / "b"
    code, _, err = run_cli(capsys, "run", PID, "--out", target, "--duration", "0.1", "--no-plots")
    assert code == 0, err
    assert (target / "results.npz").is_file()


def test_show_svg_pointing_at_a_folder(capsys, tmp_path):
    code, out, err = run_cli(capsys, "show", PID, "--svg", tmp_path)
    assert code == 2
    assert err.strip() == f"blocks show: error: --svg {tmp_path}: is a folder; give a file name"
    assert out == ""


def test_show_svg_inside_a_file(capsys, a_file):
    target = a_file / "d.svg"
    code, _, err = run_cli(capsys, "show", PID, "--svg", target)
    assert code == 2
    assert err.strip() == f"blocks show: error: --svg {target}: {a_file} is a file, not a folder"


def test_show_svg_the_system_refuses(capsys, tmp_path, monkeypatch):
    def refuse(path, data):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr("blocks.engine.results.write_atomic", refuse)
    target = tmp_path / "d.svg"
    code, _, err = run_cli(capsys, "show", PID, "--svg", target)
    assert code == 2
    assert err.strip().endswith(f"--svg {target}: cannot write it: Permission denied")
