"""Isolation (the default): the FMU runs in a child process; its crash, hang or lie is an error.

The counter FMU misbehaves in the step from t = ``misbehave_at`` as its parameter
``misbehave`` says (1 segfault, 2 ``_exit(0)``, 3 hang, 4 abort, 5 write the bytes of
the file ``BLOCKS_TEST_PAYLOAD`` into every socket of its process). In-process, each
of the first four would end (or freeze) the Python process running the tests.
"""

from __future__ import annotations

import gc
import pickle
import re
import struct
import tempfile

import pytest

from blocks.engine import Diagram, Simulator
from blocks.errors import ParameterError, SimulationError
from blocks.library import Constant
from fmu.block import FMUBlock
from fmu.errors import FMUCrashError, FMUProtocolError
from fmu.isolation.client import IsolatedRun
from fmu.run import FMURun


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    folder = tmp_path / "tmpdir"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    monkeypatch.setenv("TMPDIR", str(folder))  # the child's temporary folder too
    return folder


def counter(path, misbehave: int = 0, at: float = 0.05, **options) -> Diagram:
    starts = {"misbehave": misbehave, "misbehave_at": at} | options.pop("start_values", {})
    d = Diagram()
    d.add("counter", FMUBlock(str(path), dt=0.01, inputs=["u"], start_values=starts, **options))
    d.add("u", Constant(1.0))
    d.connect("u.y", "counter.u")
    d.record("counter.y", "counter.steps")
    return d


class OpensAFile:
    """Unpickled, this opens (creates) a file: what a pickle from the child could do."""

    def __init__(self, path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_isolation_is_the_default_and_false_runs_in_process(counter_fmu):
    isolated = FMUBlock(str(counter_fmu), dt=0.01)
    inside = FMUBlock(str(counter_fmu), dt=0.01, isolate=False)
    assert isolated.isolate is True and isinstance(isolated._run, IsolatedRun)
    assert isinstance(inside._run, FMURun)
    isolated.close()
    inside.close()


def test_an_isolated_run_equals_the_in_process_run(counter_fmu, private_tmp):
    here, there = counter(counter_fmu, isolate=False), counter(counter_fmu)
    inside, isolated = Simulator(here).run(0.2), Simulator(there).run(0.2)
    assert (inside["counter.y"] == isolated["counter.y"]).all()
    assert (inside["counter.steps"] == isolated["counter.steps"]).all()
    assert list(isolated["counter.steps"][:, 0]) == list(range(21))
    here.blocks["counter"].close()
    there.blocks["counter"].close()
    assert list(private_tmp.iterdir()) == []


@pytest.mark.parametrize(
    ("misbehave", "what"),
    [
        (1, r"was killed by SIGSEGV \(segmentation fault\)"),
        (2, r"exited with status 0"),
        (4, r"was killed by SIGABRT \(aborted\)"),
    ],
    ids=["segfault", "exit", "abort"],
)
def test_a_crash_is_a_located_error_the_rows_are_kept_and_the_fmu_not_called_again(
    counter_fmu, private_tmp, misbehave, what
):
    d = counter(counter_fmu, misbehave)
    with pytest.raises(SimulationError) as error:
        Simulator(d).run(1.0)
    message = str(error.value)
    assert message.startswith("t = 0.05 s (tick 5): block 'counter' failed in update()")
    assert "FMU counter.fmu: the FMU's process (isolated)" in message
    assert re.search(what + r" in update\(\) at t = 0.05 s", message), message
    assert isinstance(error.value.__cause__, FMUCrashError)
    results = error.value.results
    assert results.status == "failed"
    assert list(results.t) == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]  # tick 5's outputs came first
    assert list(results["counter.steps"][:, 0]) == [0, 1, 2, 3, 4, 5]
    assert list(private_tmp.iterdir()) == []  # the dead child's unpacked folder is gone
    run = d.blocks["counter"]._run
    with pytest.raises(FMUCrashError, match="earlier in this run"):
        d.blocks["counter"].update(0.06, (6,), [(1.0,)])
    assert run.process is None  # no child was started for it
    d.blocks["counter"].close()


def test_a_hang_is_killed_after_the_timeout(counter_fmu, private_tmp):
    d = counter(counter_fmu, 3, at=0.02, timeout=1.0)
    with pytest.raises(SimulationError, match=r"did not answer within 1 s and was killed") as e:
        Simulator(d).run(1.0)
    assert "t = 0.02 s (tick 2): block 'counter' failed in update()" in str(e.value)
    assert list(e.value.results["counter.steps"][:, 0]) == [0, 1, 2]
    assert list(private_tmp.iterdir()) == []


def test_a_pickle_the_fmu_writes_into_the_socket_is_refused_unread(
    counter_fmu, private_tmp, tmp_path, monkeypatch
):
    """Framed as the former protocol framed its pickles: unpickling it would make the file."""
    marker = tmp_path / "unpickled"
    data = pickle.dumps(OpensAFile(marker))
    payload = tmp_path / "payload"
    payload.write_bytes(struct.pack("!I", len(data)) + data)
    monkeypatch.setenv("BLOCKS_TEST_PAYLOAD", str(payload))
    d = counter(counter_fmu, 5, at=0.03)
    with pytest.raises(SimulationError) as error:
        Simulator(d).run(1.0)
    assert not marker.exists()
    assert isinstance(error.value.__cause__, FMUProtocolError)
    message = str(error.value)
    assert message.startswith("t = 0.03 s (tick 3): block 'counter' failed in update(): ")
    assert "sent bytes that are not a message" in message
    assert "it was killed (nothing it sent was used)" in message
    assert list(error.value.results["counter.steps"][:, 0]) == [0, 1, 2, 3]
    assert d.blocks["counter"]._run.process is None
    assert list(private_tmp.iterdir()) == []
    d.blocks["counter"].close()


def test_after_a_crash_the_next_run_starts_a_new_child(counter_fmu, private_tmp):
    d = counter(counter_fmu, 1, at=0.05)
    sim = Simulator(d)
    with pytest.raises(SimulationError, match="SIGSEGV"):
        sim.run(1.0)
    assert sim.run(0.04).status == "completed"  # stops before the segfault
    d.blocks["counter"].close()


def test_fmu_errors_and_stop_requests_cross_the_process_boundary(counter_fmu, private_tmp):
    stopped = Simulator(counter(counter_fmu, start_values={"stop_at": 0.03}))
    results = stopped.run(1.0)
    assert results.status == "stopped"
    assert "fmi2Terminated" in results.metadata["stop_reason"]
    d = Diagram()
    d.add("counter", FMUBlock(str(counter_fmu), dt=0.01))
    for name, value in (("u", 1.0), ("n", 2.5), ("mode", 1.0), ("on", 0.0)):
        d.add(name, Constant(value))
        d.connect(f"{name}.y", f"counter.{name}")
    d.record(*(f"counter.{port.name}" for port in d.blocks["counter"].output_ports))
    with pytest.raises(SimulationError, match=r"FMUValueError: FMU counter.fmu: input port 'n'"):
        Simulator(d).run(0.1)
    del stopped, d
    gc.collect()


def test_timeout_needs_isolation_and_must_be_positive(counter_fmu):
    with pytest.raises(ParameterError, match="timeout applies to an isolated FMU only"):
        FMUBlock(str(counter_fmu), dt=0.01, isolate=False, timeout=5.0)
    with pytest.raises(ParameterError, match="timeout .* must be a positive number"):
        FMUBlock(str(counter_fmu), dt=0.01, timeout=0)
    with pytest.raises(ParameterError, match="isolate must be true or false"):
        FMUBlock(str(counter_fmu), dt=0.01, isolate="yes")


def test_a_feedthrough_fmu_isolated_equals_in_process(any_lag_fmu, private_tmp):
    """e = k u - y feeds u through: each output is asked for (no read-ahead)."""

    def lag(**options):
        d = Diagram()
        d.add("u", Constant(1.0))
        d.add("lag", FMUBlock(str(any_lag_fmu), dt=0.01, **options))
        d.connect("u.y", "lag.u")
        d.record("lag.y", "lag.e")
        return d

    here, there = lag(isolate=False), lag()
    assert there.blocks["lag"]._run.read_ahead is False
    a, b = Simulator(here).run(0.3), Simulator(there).run(0.3)
    assert (a["lag.y"] == b["lag.y"]).all() and (a["lag.e"] == b["lag.e"]).all()
    here.blocks["lag"].close()
    there.blocks["lag"].close()
