"""``blocks export RESULTS --csv``: the CSV a save leaves out (a long run), written on demand."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from blocks import Diagram, Members, Results, Simulator
from blocks.cli.main import main
from blocks.engine import results_writing
from blocks.library import Gain, Sine

#: These tests send this process signals (see conftest.signals_to_self).
pytestmark = pytest.mark.usefixtures("signals_to_self")

PID = Path(__file__).resolve().parents[2] / "diagrams" / "pid_multirate.yaml"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture
def short(tmp_path, capsys) -> Path:
    """A run short enough for the save to write its CSV (and draw its plot)."""
    out = tmp_path / "short"
    assert run(capsys, "run", str(PID), "--out", str(out), "--duration", "0.5")[0] == 0
    return out


@pytest.fixture
def long(tmp_path, capsys, monkeypatch) -> Path:
    """The same run saved as a long one: rows files, no CSV."""
    out = tmp_path / "long"
    with monkeypatch.context() as patch:
        patch.setattr("blocks.engine.results.MAX_NPZ_BYTES", -1)
        patch.setattr(results_writing, "MAX_CSV_BYTES", -1)
        assert run(capsys, "run", str(PID), "--out", str(out), "--duration", "0.5")[0] == 0
    assert "results.csv" not in os.listdir(out)
    return out


def test_the_export_of_a_long_run_is_the_csv_a_short_run_writes(short, long, capsys):
    before = contents(long)
    code, out, err = run(capsys, "export", str(long), "--csv")
    assert code == 0, err
    assert out.startswith(f"wrote {long}/results.csv (")
    after = contents(long)
    assert after.pop("results.csv") == (short / "results.csv").read_bytes()
    assert after == before  # the rows, metadata, diagram and PNG are carried over
    assert sorted(os.listdir(long.parent)) == ["long", "short"]


def test_the_export_of_a_short_run_rewrites_the_same_csv(short, capsys):
    before = contents(short)
    assert run(capsys, "export", str(short), "--csv")[0] == 0
    assert contents(short) == before


def test_the_export_goes_to_a_file_or_to_stdout(short, long, tmp_path, capsys):
    target = tmp_path / "elsewhere" / "signals.csv"
    code, out, _ = run(capsys, "export", str(long), "--csv", "--out", str(target))
    assert code == 0 and out.startswith(f"wrote {target} (")
    assert target.read_bytes() == (short / "results.csv").read_bytes()
    assert "results.csv" not in os.listdir(long)
    code, out, _ = run(capsys, "export", str(long), "--csv", "--out", "-")
    assert code == 0 and out == (short / "results.csv").read_text()


def test_the_export_of_a_members_run_in_rows_files(tmp_path, capsys, monkeypatch):
    d = Diagram("members")
    d.add("s", Sine(1.0, 3.0, width=2))
    d.add("g", Gain(Members([1.0, -2.0, 3.0]), width=2))
    d.connect("s.y", "g.u")
    d.record("s.y", "g.y")
    results = Simulator(d, base_step=0.01).run(3.0)
    monkeypatch.setattr("blocks.engine.results.MAX_NPZ_BYTES", -1)
    results.save(tmp_path / "out")
    assert "rows-0.npy" in os.listdir(tmp_path / "out")
    target = tmp_path / "members.csv"
    assert run(capsys, "export", str(tmp_path / "out"), "--csv", "--out", str(target))[0] == 0
    assert target.read_text() == results.to_csv()
    assert target.read_text().splitlines()[0].startswith("t,s.y[0][0],s.y[0][1],s.y[1][0]")


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_export_leaves_the_folder_as_it_was(long, capsys, monkeypatch, signum, code):
    before = contents(long)
    real = results_writing.write_csv_rows

    def interrupted(stream, *args):
        real(stream, *args)
        os.kill(os.getpid(), signum)
        time.sleep(1)  # the handler runs here

    monkeypatch.setattr("blocks.engine.results.write_csv_rows", interrupted)
    assert run(capsys, "export", str(long), "--csv")[0] == code
    target = long.parent / "signals.csv"
    assert run(capsys, "export", str(long), "--csv", "--out", str(target))[0] == code
    assert contents(long) == before
    assert sorted(os.listdir(long.parent)) == ["long"]  # no staging folder, no temporary file


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: None, "{p}: no such folder; give a folder written by `blocks run`"),
        (
            lambda p: p.mkdir(),
            "{p} holds no results.npz nor rows files: give a folder written by `blocks run`",
        ),
    ],
)
def test_a_folder_without_results_is_a_usage_error(tmp_path, capsys, make, message):
    folder = tmp_path / "nothing"
    make(folder)
    code, out, err = run(capsys, "export", str(folder), "--csv")
    assert code == 2 and out == ""
    assert err == f"blocks export: error: {message.format(p=folder)}\n"


def test_a_format_must_be_named(short, capsys):
    code, _, err = run(capsys, "export", str(short))
    assert code == 2 and "one of the arguments --csv is required" in err
    assert isinstance(Results.load(short), Results)
