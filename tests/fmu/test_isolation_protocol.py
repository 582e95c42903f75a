"""The isolated FMU's protocol: data only, every message checked, a hostile child a clean error.

The first tests drive :class:`~fmu.isolation.protocol.Wire` over a socket pair; the
last ones replace the child process by a small Python program that speaks the
protocol correctly for three steps and then misbehaves as a hostile FMU could.
"""

from __future__ import annotations

import json
import math
import pickle
import re
import socket
import struct
import sys

import pytest

from blocks.engine import Diagram, Simulator
from blocks.errors import SimulationError
from blocks.library import Constant
from fmu.block import FMUBlock
from fmu.errors import FMUCrashError, FMUError, FMUProtocolError, FMUValueError
from fmu.isolation import client
from fmu.isolation.protocol import (
    ANSWERS,
    ERROR,
    HEADER_SIZE,
    MAGIC,
    MAX_TEXT,
    OUTPUTS,
    STEPPED,
    STOP,
    ProtocolError,
    Wire,
    encode,
    error_text,
    printable,
    rebuild_error,
)

from .test_isolation import OpensAFile

GUARD = 300.0  # s: only so that a broken test cannot wait for ever


@pytest.fixture
def pair():
    a, b = socket.socketpair()
    yield a, Wire(b)
    a.close()
    b.close()


def test_values_and_text_arrive_bit_for_bit(pair):
    sender, wire = pair
    values = (0.1, -0.0, math.inf, -math.inf, 5e-324, 1.7976931348623157e308, math.nan)
    sender.sendall(encode(OUTPUTS, 7, 0.25, 0.5, values, "ünïcode ✓"))
    message = wire.recv(GUARD, ANSWERS, max_values=7)
    assert (message.kind, message.n, message.t, message.t_next) == (OUTPUTS, 7, 0.25, 0.5)
    assert struct.pack("<7d", *message.values) == struct.pack("<7d", *values)
    assert message.text == "ünïcode ✓"


def test_a_pickle_is_bytes_that_are_not_a_message_and_is_never_unpickled(pair, tmp_path):
    marker = tmp_path / "unpickled"
    data = pickle.dumps(OpensAFile(marker))
    sender, wire = pair
    sender.sendall(struct.pack("!I", len(data)) + data)
    with pytest.raises(ProtocolError, match="bytes that are not a message"):
        wire.recv(GUARD, ANSWERS)
    assert not marker.exists()


def header(kind: int, count: int = 0, size: int = 0, magic: bytes = MAGIC) -> bytes:
    return struct.pack("<4sB3xqddII", magic, kind, 0, 0.0, 0.0, count, size)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (header(99), "a message of kind 99 where one of error, outputs, stepped was expected"),
        (header(1), "a message of kind 'open' where one of error, outputs, stepped was expected"),
        (header(OUTPUTS, count=3), "a message of 3 values where at most 2 fit"),
        (header(OUTPUTS, count=2**32 - 1), "of 4294967295 values where at most 2 fit"),
        (header(ERROR, size=2**32 - 1), "4294967295 bytes of text"),
        (header(OUTPUTS, magic=b"BKF2"), "bytes that are not a message"),
    ],
    ids=["unknown-kind", "request-kind", "one-value-too-many", "huge-count", "huge-text", "v2"],
)
def test_a_bad_header_is_refused_before_its_payload_is_read(pair, data, message):
    """No payload follows: a receiver that waited for it would time out instead."""
    sender, wire = pair
    sender.sendall(data)
    with pytest.raises(ProtocolError, match=message):
        wire.recv(GUARD, frozenset({OUTPUTS, STEPPED, ERROR}), max_values=2)


def test_text_that_is_not_utf8_is_refused(pair):
    sender, wire = pair
    sender.sendall(header(STOP, size=2) + b"\xff\xfe")
    with pytest.raises(ProtocolError, match="text that is not UTF-8"):
        wire.recv(GUARD, ANSWERS)


def test_a_message_must_be_whole_before_the_deadline(pair):
    sender, wire = pair
    sender.sendall(encode(OUTPUTS, values=(1.0,))[: HEADER_SIZE + 3])
    with pytest.raises(TimeoutError):
        wire.recv(0.2, ANSWERS, max_values=1)
    sender.close()
    with pytest.raises(EOFError):
        wire.recv(GUARD, ANSWERS, max_values=1)


def test_sending_to_a_peer_that_never_reads_is_held_to_the_deadline(pair):
    """More than the socket buffers hold: the sender waits for room, at most its timeout."""
    _, wire = pair
    with pytest.raises(TimeoutError):
        wire.send(encode(OUTPUTS, values=(0.0,) * 2_000_000), timeout=0.2)


def test_errors_cross_as_their_class_with_their_fields():
    sent = FMUError("lag.fmu", "fmi2DoStep", "returned status Error (3)", status=3, log=("a", "b"))
    back = rebuild_error(error_text(sent))
    assert type(back) is FMUError and str(back) == str(sent)
    assert (back.fmu, back.call, back.status, back.log) == ("lag.fmu", "fmi2DoStep", 3, ("a", "b"))
    assert back.time is None and back.results is None
    value = rebuild_error(error_text(FMUValueError("c.fmu", "input port 'n' = 2.5 ...")))
    assert type(value) is FMUValueError and value.fmu == "c.fmu"
    other = rebuild_error(error_text(ZeroDivisionError("division by zero")))
    assert type(other) is SimulationError and str(other) == "ZeroDivisionError: division by zero"


def test_an_error_of_any_length_fits_in_a_message():
    log = tuple("\x1b" * 5000 for _ in range(100))
    text = error_text(FMUError("x.fmu", "fmi2DoStep", "\x00" * 10**6, status=3, log=log))
    assert len(text.encode()) <= MAX_TEXT
    back = rebuild_error(text)
    assert str(back).endswith(" ... (shortened)") and len(back.log) == 64


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", "not valid JSON"),
        ("[" * 100_000 + "]" * 100_000, "not valid JSON"),
        ("1" * 5000, "not valid JSON"),
        ('["FMUError"]', "not an object of class, message and fields"),
        ('{"class": "SystemExit", "message": "bye"}', "of class 'SystemExit'"),
        ('{"class": "os.system", "message": "id"}', "of class 'os.system'"),
        ('{"class": "FMUError", "message": 3}', "message is not text"),
        ('{"class": "FMUError", "message": "m", "fields": {"__class__": 1}}', "'__class__'"),
        ('{"class": "FMUError", "message": "m", "fields": {"results": 1}}', "'results'"),
        ('{"class": "FMUError", "message": "m", "fields": {"status": true}}', "status is a bool"),
        ('{"class": "FMUError", "message": "m", "fields": {"log": [1]}}', "log is not a list"),
        ('{"class": "FMUError", "message": "m", "code": 1}', "not an object of class"),
    ],
)
def test_an_error_that_breaks_the_rules_is_refused(text, message):
    with pytest.raises(ProtocolError, match=message):
        rebuild_error(text)


def test_control_characters_from_the_child_reach_no_terminal():
    assert printable("plain\ttext\n") == "plain\ttext\n"
    assert printable("\x1b[2J\x07red") == "\\x1b[2J\\x07red"
    error = rebuild_error(json.dumps({"class": "SimulationError", "message": "\x1b]0;owned\x07"}))
    assert str(error) == "\\x1b]0;owned\\x07"


# -- a hostile child --------------------------------------------------------------------------

HOSTILE = """\
import os, pickle, struct, sys, time
from fmu.isolation.protocol import *

N_OUTPUTS, MODE, MARKER = {n_outputs}, {mode!r}, {marker!r}

class OpensAFile:
    def __reduce__(self):
        return (open, (MARKER, "w"))

wire = Wire(__import__("socket").socket(fileno=int(sys.argv[1])))
while True:
    request = wire.recv(None, REQUESTS)
    if request.kind in (OPEN, PREPARE, CLOSE):
        wire.send(encode(DONE))
        continue
    n = request.n
    outputs = [float(n)] * N_OUTPUTS
    if n < 3:
        if request.kind == OUTPUT:
            wire.send(encode(OUTPUTS, n, values=outputs))
        else:
            wire.send(encode(STEPPED_AND_READ, n + 1, values=[float(n + 1)] * N_OUTPUTS))
        continue
    if MODE == "pickle":
        data = pickle.dumps(OpensAFile())
        wire.send(struct.pack("!I", len(data)) + data)
    elif MODE == "count":
        wire.send(encode(STEPPED_AND_READ, n + 1, values=outputs + [1.0]))
    elif MODE == "step":
        wire.send(encode(STEPPED_AND_READ, n + 7, values=outputs))
    elif MODE == "class":
        wire.send(encode(ERROR, text='{{"class": "SystemExit", "message": "bye"}}'))
    elif MODE == "half":
        wire.send(encode(STEPPED, n + 1)[:10])
        os._exit(3)
    elif MODE == "trickle":
        for byte in encode(STEPPED, n + 1):
            wire.send(bytes([byte]))
            time.sleep(0.5)
    time.sleep(3600)
"""


def hostile_run(counter_fmu, tmp_path, monkeypatch, mode: str, **options):
    """Run the counter block with the hostile child in ``mode``; the error, the rows."""
    block = FMUBlock(str(counter_fmu), dt=0.01, inputs=["u"], **options)
    script = HOSTILE.format(
        n_outputs=block._run.n_outputs, mode=mode, marker=str(tmp_path / "unpickled")
    )
    monkeypatch.setattr(client, "SERVER_COMMAND", (sys.executable, "-c", script))
    d = Diagram()
    d.add("counter", block)
    d.add("u", Constant(1.0))
    d.connect("u.y", "counter.u")
    d.record("counter.steps")
    with pytest.raises(SimulationError) as error:
        Simulator(d).run(1.0)
    assert block._run.process is None  # killed, or gone
    results = error.value.results
    assert results.status == "failed"
    assert list(results["counter.steps"][:, 0]) == [0, 1, 2, 3]  # the hostile child's values
    block.close()
    return error.value


@pytest.mark.parametrize(
    ("mode", "message"),
    [
        ("pickle", r"sent bytes that are not a message \(they begin b'\\x00\\x00"),
        ("count", r"sent a message of \d+ values where at most \d+ fit"),
        ("step", r"sent an answer 'stepped\+read' for step 10 .* where step 4 .* was expected"),
        ("class", r"sent an error of class 'SystemExit', not one it may send"),
    ],
)
def test_a_lying_child_is_killed_and_nothing_it_sent_is_used(
    counter_fmu, tmp_path, monkeypatch, mode, message
):
    error = hostile_run(counter_fmu, tmp_path, monkeypatch, mode)
    assert str(error).startswith("t = 0.03 s (tick 3): block 'counter' failed in update(): ")
    assert isinstance(error.__cause__, FMUProtocolError)
    assert re.search(message, str(error)), str(error)
    assert "it was killed (nothing it sent was used)" in str(error)
    assert not (tmp_path / "unpickled").exists()


def test_a_child_that_dies_mid_message_is_a_crash(counter_fmu, tmp_path, monkeypatch):
    error = hostile_run(counter_fmu, tmp_path, monkeypatch, "half")
    assert isinstance(error.__cause__, FMUCrashError)
    assert "the FMU's process (isolated) exited with status 3 in update() at t = 0.03 s" in str(
        error
    )


def test_a_child_that_trickles_its_answer_is_held_to_the_timeout(
    counter_fmu, tmp_path, monkeypatch
):
    """The timeout bounds the whole answer, not each of its bytes."""
    error = hostile_run(counter_fmu, tmp_path, monkeypatch, "trickle", timeout=2.0)
    assert "did not answer within 2 s and was killed in update() at t = 0.03 s" in str(error)
