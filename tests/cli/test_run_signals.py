"""SIGTERM stops ``blocks run`` as Ctrl-C does: at the next tick, results saved, exit 143."""

from __future__ import annotations

import contextlib
import importlib
import mmap
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from blocks import Results
from blocks.cli.main import main
from blocks.cli.progress import StopSignals
from blocks.engine import results_writing
from blocks.engine.results_rows import HEADER_BYTES, RowFile
from blocks.engine.simulator import CHUNK_TICKS

#: These tests send this process signals (see conftest.signals_to_self).
pytestmark = pytest.mark.usefixtures("signals_to_self")

LONG_RUN = """\
base_step: 0.001
duration: {duration}
blocks:
  clock: {{type: function, function: "signals_helper:{function}", feedthrough: false}}
record: [clock.y]
"""

HELPER = """\
import os
import signal
import struct
from pathlib import Path

LAST = None  # a buffer shared with the test: the last time computed, for a forked run
STOP = 0.02
SIGNAL = signal.SIGTERM
SENT = []

def mark(t):
    if LAST is not None:
        LAST[:8] = struct.pack("d", t)
    if t >= 0.01 and not Path("running").exists():
        Path("running").touch()
    return t

def stop_at(t):
    if t >= STOP and not SENT:
        SENT.append(t)
        os.kill(os.getpid(), SIGNAL)
    return t

def term_at_20ms(t):
    if t >= 0.02:
        os.kill(os.getpid(), signal.SIGTERM)
    return t
"""


def diagram(folder: Path, function: str, duration: float) -> Path:
    (folder / "signals_helper.py").write_text(HELPER)
    path = folder / f"{function}.yaml"
    path.write_text(LONG_RUN.format(function=function, duration=duration))
    return path


def test_sigterm_in_a_real_process_saves_and_exits_143(tmp_path):
    path = diagram(tmp_path, "mark", duration=10_000.0)
    proc = subprocess.Popen(
        [sys.executable, "-m", "blocks", "run", str(path), "--out", "out"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 30
        while not (tmp_path / "running").exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run did not start"
            time.sleep(0.01)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    line = out.strip().splitlines()[-1]
    assert line.startswith("mark: interrupted by SIGTERM, ") and line.endswith(" in out/"), line
    results = Results.load(tmp_path / "out")
    assert results.status == "interrupted"
    assert 0.01 <= results.t[-1] < 10_000.0


def helper_module(tmp_path: Path, monkeypatch) -> object:
    """The diagrams' helper module, imported here (a forked run shares it)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    diagram(tmp_path, "mark", duration=1.0)
    helper = importlib.import_module("signals_helper")
    monkeypatch.setattr(helper, "SENT", [])
    return helper


@pytest.fixture
def long_run_layout(monkeypatch):
    """Saves as of a run too long for results.npz and results.csv: only the rows files."""
    monkeypatch.setattr("blocks.engine.results.MAX_NPZ_BYTES", -1)
    monkeypatch.setattr(results_writing, "MAX_CSV_BYTES", -1)


def fork_main(argv: list[str], log: Path) -> int:
    """A child process running ``blocks`` with ``argv`` (output into ``log``); its pid."""
    pid = os.fork()
    if pid == 0:  # the child: never return into pytest
        code = 70
        try:
            sys.stdout = sys.stderr = open(log, "w")  # noqa: SIM115 - the child's whole life
            code = main(argv)
            sys.stdout.flush()
        finally:
            os._exit(code)
    return pid


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_on_a_long_run_leaves_every_row_it_computed(
    tmp_path, monkeypatch, long_run_layout, signum, code
):
    """SIGTERM or SIGINT from outside: the folder holds every row up to the tick the signal
    broke off, each as computed, whole and loadable, in the layout of a long run."""
    helper = helper_module(tmp_path, monkeypatch)
    last = mmap.mmap(-1, 8)
    monkeypatch.setattr(helper, "LAST", last)
    path = diagram(tmp_path, "mark", duration=10_000.0)
    pid = fork_main(["run", str(path), "--out", "out"], tmp_path / "log")
    status = None
    try:
        while not (tmp_path / "running").exists():
            assert os.waitpid(pid, os.WNOHANG) == (0, 0), (tmp_path / "log").read_text()
            time.sleep(0.01)
        time.sleep(0.2)  # rows past the first chunk
        os.kill(pid, signum)
        _, status = os.waitpid(pid, 0)
    finally:
        if status is None:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    log = (tmp_path / "log").read_text()
    assert os.waitstatus_to_exitcode(status) == code, log
    assert "Traceback" not in log
    results = Results.load(tmp_path / "out")
    assert results.status == "interrupted"
    n = len(results.t)
    np.testing.assert_array_equal(results.t, np.arange(n) * 0.001)
    np.testing.assert_array_equal(results["clock.y"][:, 0], results.t)
    computed = round(struct.unpack("d", last[:8])[0] / 0.001)  # the last tick the block ran
    assert n - 1 in (computed, computed - 1), (n, computed)  # that tick's row, if it was made
    assert sorted(os.listdir(tmp_path / "out")) == [
        "diagram.yaml",
        "metadata.json",
        "rows-0.npy",
        "time-0.npy",
    ]
    assert not [p for p in os.listdir(tmp_path) if "saving" in p or "unsaved" in p]


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_the_save_after_a_signal_writes_one_chunk_whatever_the_run_length(
    tmp_path, capsys, monkeypatch, long_run_layout, signum, code
):
    """What is written after the signal is the rows since the last chunk went to disk, and the
    headers: at most one chunk, for a run stopped after 2.5 s or ten times as long."""
    helper = helper_module(tmp_path, monkeypatch)
    monkeypatch.setattr(helper, "SIGNAL", signum)
    written = {"after": 0, "all": 0}
    real_write = RowFile._write

    def counted(self, offset, data):
        written["all"] += len(memoryview(data).cast("B"))
        if helper.SENT:
            written["after"] += len(memoryview(data).cast("B"))
        real_write(self, offset, data)

    monkeypatch.setattr(RowFile, "_write", counted)
    after = {}
    for stop in (2.5, 25.5):
        monkeypatch.setattr(helper, "STOP", stop)
        monkeypatch.setattr(helper, "SENT", [])
        written.update(after=0, all=0)
        path = diagram(tmp_path, "stop_at", duration=1000.0)
        out = tmp_path / f"out{stop}"
        argv = ["run", str(path), "--out", str(out), "--engine", "interpreted"]
        assert main(argv) == code
        capsys.readouterr()
        results = Results.load(out)
        assert results.status == "interrupted"
        assert len(results.t) == round(stop / 0.001)  # every tick before the one signalled
        after[stop] = written["after"]
        assert written["all"] >= len(results.t) * 16  # the counts see every row written
    row_bytes = 8 + 8  # a time and one component
    pending = 500 * row_bytes  # the signal came 500 ticks into a chunk of CHUNK_TICKS
    for stop, n in after.items():
        assert pending <= n <= CHUNK_TICKS * row_bytes + 4 * HEADER_BYTES, (stop, n)


def test_sigterm_stops_at_the_tick_it_came_in(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = diagram(tmp_path, "term_at_20ms", duration=10.0)
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 143, err
    assert "term_at_20ms: interrupted by SIGTERM, 0.019 s simulated in " in out
    results = Results.load(tmp_path / "out")
    assert results.status == "interrupted"
    assert results.t[-1] == pytest.approx(0.019)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler is put back


def test_a_signal_during_the_save_lets_the_save_finish(tmp_path, capsys, monkeypatch):
    original = Results.write_into

    def terminated_while_writing(self, staging, *notes):
        os.kill(os.getpid(), signal.SIGTERM)
        return original(self, staging, *notes)

    monkeypatch.setattr(Results, "write_into", terminated_while_writing)
    pid = Path(__file__).resolve().parents[2] / "diagrams" / "pid_multirate.yaml"
    out = tmp_path / "out"
    code = main(["run", str(pid), "--out", str(out), "--duration", "0.1", "--no-plots"])
    _, err = capsys.readouterr()
    assert code == 0
    assert err.strip().endswith("SIGTERM came after the run; the save was finished first")
    assert Results.load(out).status == "completed"


def test_a_second_signal_during_the_save_abandons_it(tmp_path, capsys, monkeypatch):
    pid = Path(__file__).resolve().parents[2] / "diagrams" / "pid_multirate.yaml"
    out = tmp_path / "out"
    argv = ["run", str(pid), "--out", str(out), "--duration", "0.1", "--no-plots"]
    assert main(argv) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    original = Results.write_into

    def terminated_twice(self, staging, *notes):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1)
        return original(self, staging, *notes)

    monkeypatch.setattr(Results, "write_into", terminated_twice)
    code = main(["run", str(pid), "--out", str(out), "--duration", "0.2", "--no-plots"])
    _, err = capsys.readouterr()
    assert code == 143
    assert err.strip() == (
        f"blocks run: SIGTERM: the save was abandoned: {out}/ holds what it held before"
    )
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_stop_signals_raise_during_the_run():
    # The handlers before, restored after: Python's own, or SIG_IGN for SIGINT where the
    # suite was started in the background by a shell without job control.
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with StopSignals() as stop:
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)  # the handler runs here
        assert stop.received == signal.SIGTERM and stop.name == "SIGTERM"
    assert {s: signal.getsignal(s) for s in before} == before


def test_after_the_last_tick_the_first_signal_is_noted_and_a_second_raises():
    calls = []
    with StopSignals() as stop:
        watched = stop.watch(lambda k, n: calls.append(k))
        watched(5, 10)
        watched(10, 10)  # the last tick: from here the save is protected
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)
        assert stop.received == signal.SIGINT
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)
        assert stop.received == signal.SIGINT  # the first one is kept
    assert calls == [5, 10]


HELPER = textwrap.dedent(HELPER)


def test_a_signal_whose_interrupt_was_lost_stops_the_run_at_the_next_report():
    """A handler that runs inside a garbage collector's callback (hypothesis installs one) or a
    ``__del__`` raises into code that only prints the exception; the next report raises it."""
    calls = []
    with StopSignals() as stop:
        watched = stop.watch(lambda k, n: calls.append(k))
        watched(5, 10)
        with contextlib.suppress(KeyboardInterrupt):  # what Python does with an exception
            stop._handle(signal.SIGINT, None)  # raised in a gc callback: print it, go on
        with pytest.raises(KeyboardInterrupt):
            watched(6, 10)
    assert calls == [5]
