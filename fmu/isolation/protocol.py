"""The messages between an isolated fmu block and its child process: data only, checked on arrival.

The child runs the FMU's native code, so whatever it sends may have been
written by that code: the parent treats every byte from the child as untrusted
input. A message therefore carries nothing that can make an object, only
numbers and text, in a fixed layout:

========  ======  ===============================================================
field     bytes   what
========  ======  ===============================================================
magic     4       ``b"BKF1"`` (the format and its version)
kind      1       one of the kinds below (anything else is refused)
(pad)     3       unused
n         8       signed integer: the communication step the message is about
t         8       float64, s: the time of the hit
t_next    8       float64, s: the next hit (``update+read`` only)
count     4       unsigned: how many float64 values follow
size      4       unsigned: how many bytes of UTF-8 text follow them
values    8·count float64, little-endian: inputs or outputs, flat, in port order
text      size    UTF-8: the open request's arguments and an error's details (JSON),
                  a stop request's reason (plain)
========  ======  ===============================================================

The receiver caps ``count`` and ``size`` before it reads the payload (the
parent knows exactly how many outputs an answer may carry), and waits at most
a deadline for the whole message. JSON text is parsed by :func:`json.loads`,
which makes only dicts, lists, strings and numbers, and then checked field by
field; an error is rebuilt only as one of a fixed list of classes. A message
that breaks any rule raises :class:`ProtocolError` saying what was wrong.
"""

from __future__ import annotations

import json
import math
import os
import select
import socket
import struct
import time
from collections.abc import Sequence
from typing import Any, NamedTuple

from blocks.errors import DiagramError, ParameterError, SimulationError
from fmu.errors import FMUError, FMUFileError, FMUSolverError, FMUValueError

MAGIC = b"BKF1"
_HEADER = struct.Struct("<4sB3xqddII")
HEADER_SIZE = _HEADER.size

# -- kinds: the parent's requests -----------------------------------------------------------
OPEN, PREPARE, OUTPUT, UPDATE, UPDATE_AND_READ, CLOSE = 1, 2, 3, 4, 5, 6
# -- kinds: the child's answers -------------------------------------------------------------
#: Done, nothing to carry (open, prepare, close).
DONE = 16
#: The outputs at step ``n``: ``values``.
OUTPUTS = 17
#: The FMU stepped; ``n`` is the step it is now at.
STEPPED = 18
#: The FMU stepped to ``n``, and ``values`` are its outputs there (update+read).
STEPPED_AND_READ = 19
#: The FMU asked to end the simulation; ``text`` is the reason.
STOP = 20
#: A call failed; ``text`` is the error as JSON (:func:`error_text`).
ERROR = 21

REQUESTS = frozenset({OPEN, PREPARE, OUTPUT, UPDATE, UPDATE_AND_READ, CLOSE})
ANSWERS = frozenset({DONE, OUTPUTS, STEPPED, STEPPED_AND_READ, STOP, ERROR})
KIND_NAMES = {
    OPEN: "open",
    PREPARE: "prepare",
    OUTPUT: "output",
    UPDATE: "update",
    UPDATE_AND_READ: "update+read",
    CLOSE: "close",
    DONE: "done",
    OUTPUTS: "outputs",
    STEPPED: "stepped",
    STEPPED_AND_READ: "stepped+read",
    STOP: "stop",
    ERROR: "error",
}

#: Most bytes of text a message may carry (an error with the FMU's log messages).
MAX_TEXT = 1 << 20
#: Most float64 values a message may carry when the receiver knows no tighter bound.
MAX_VALUES = 1 << 20
#: Bytes asked of the socket at a time (a message of a small FMU is one read).
_CHUNK = 1 << 16


class ProtocolError(Exception):
    """A message broke the format: its text says how (``a message of kind 200``)."""


class Message(NamedTuple):
    """One message: its kind, step, times, float64 values and text."""

    kind: int
    n: int = 0
    t: float = 0.0
    t_next: float = 0.0
    values: tuple[float, ...] = ()
    text: str = ""

    @property
    def name(self) -> str:
        """The kind's name (``"outputs"``)."""
        return KIND_NAMES.get(self.kind, f"kind {self.kind}")


_value_structs: dict[int, struct.Struct] = {}


def _values_struct(count: int) -> struct.Struct:
    found = _value_structs.get(count)
    if found is None:
        found = _value_structs[count] = struct.Struct(f"<{count}d")
    return found


def encode(
    kind: int,
    n: int = 0,
    t: float = 0.0,
    t_next: float = 0.0,
    values: Sequence[float] = (),
    text: str = "",
) -> bytes:
    """The bytes of one message (``values`` are packed as float64: a non-number is a TypeError)."""
    data = text.encode("utf-8") if text else b""
    count = len(values)
    try:
        packed = _values_struct(count).pack(*values) if count else b""
    except struct.error as exc:
        raise TypeError(f"a value is not a number: {exc}") from None
    return _HEADER.pack(MAGIC, kind, n, t, t_next, count, len(data)) + packed + data


class Wire:
    """Messages over a connected stream socket; every message read is checked.

    ``recv`` raises :class:`TimeoutError` when the whole message has not come
    within its deadline, :class:`EOFError` when the other side closed the
    connection, :class:`ProtocolError` when what came is not a valid message.
    The socket is put in non-blocking mode and waited on with ``poll``, so that
    a deadline bounds sending as well as receiving (a peer that never reads
    cannot block the sender) at one system call per wait.
    """

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        sock.setblocking(False)
        self._buffer = bytearray()
        self._readable = select.poll()
        self._readable.register(sock.fileno(), select.POLLIN)
        self._writable = select.poll()
        self._writable.register(sock.fileno(), select.POLLOUT)

    def send(self, message: bytes, timeout: float | None = None) -> None:
        """Send the bytes of one message (:func:`encode`) within ``timeout`` s (None: no limit)."""
        self._send(message, _deadline(timeout))

    def recv(
        self,
        timeout: float | None,
        kinds: frozenset[int],
        max_values: int = MAX_VALUES,
        max_text: int = MAX_TEXT,
    ) -> Message:
        """The next message, of one of ``kinds``, with at most ``max_values`` values and
        ``max_text`` bytes of text, all within ``timeout`` seconds (None: no limit)."""
        return self._recv(_deadline(timeout), kinds, max_values, max_text)

    def ask(
        self,
        message: bytes,
        timeout: float | None,
        kinds: frozenset[int],
        max_values: int = MAX_VALUES,
        max_text: int = MAX_TEXT,
    ) -> Message:
        """Send ``message`` and receive the answer (as :meth:`recv`), both within ``timeout`` s."""
        deadline = _deadline(timeout)
        self._send(message, deadline)
        return self._recv(deadline, kinds, max_values, max_text)

    def _send(self, message: bytes, deadline: float | None) -> None:
        data = memoryview(message)
        while data:
            try:
                data = data[self.sock.send(data) :]
            except BlockingIOError:  # the peer's buffer is full: wait until it reads
                self._wait(self._writable, deadline)

    def _recv(
        self, deadline: float | None, kinds: frozenset[int], max_values: int, max_text: int
    ) -> Message:
        header = self._take(HEADER_SIZE, deadline)
        magic, kind, n, t, t_next, count, size = _HEADER.unpack(header)
        if magic != MAGIC:
            raise ProtocolError(f"bytes that are not a message (they begin {bytes(header[:8])!r})")
        if kind not in kinds:
            expected = ", ".join(sorted(KIND_NAMES[k] for k in kinds))
            raise ProtocolError(
                f"a message of kind {KIND_NAMES.get(kind, kind)!r} where one of {expected} "
                "was expected"
            )
        if count > max_values:
            raise ProtocolError(f"a message of {count} values where at most {max_values} fit")
        if size > max_text:
            raise ProtocolError(f"a message of {size} bytes of text (at most {max_text})")
        if not count and not size:
            return Message(kind, n, t, t_next)
        payload = self._take(8 * count + size, deadline)
        values = _values_struct(count).unpack_from(payload) if count else ()
        try:
            text = payload[8 * count :].decode("utf-8") if size else ""
        except UnicodeDecodeError as exc:
            raise ProtocolError(f"text that is not UTF-8 ({exc.reason})") from None
        return Message(kind, n, t, t_next, values, text)

    def _take(self, n: int, deadline: float | None) -> bytes:
        """The next ``n`` bytes, read before ``deadline`` (a ``time.monotonic`` time)."""
        buffer = self._buffer
        while len(buffer) < n:
            self._wait(self._readable, deadline)
            try:
                chunk = self.sock.recv(max(_CHUNK, n - len(buffer)))
            except BlockingIOError:
                continue
            if not chunk:
                raise EOFError("the other side closed the connection")
            buffer += chunk
        data = bytes(buffer[:n])
        del buffer[:n]
        return data

    @staticmethod
    def _wait(poller: select.poll, deadline: float | None) -> None:
        """Wait until ``poller`` reports the socket ready (or hung up), or raise TimeoutError.

        A signal while waiting runs its Python handler (Ctrl-C raises KeyboardInterrupt).
        """
        left = _left(deadline)
        if not poller.poll(None if left is None else max(1, math.ceil(left * 1000))):
            raise TimeoutError("no complete message before the deadline")

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


def _deadline(timeout: float | None) -> float | None:
    """The ``time.monotonic`` time ``timeout`` seconds from now (None: none)."""
    return None if timeout is None else time.monotonic() + timeout


def _left(deadline: float | None) -> float | None:
    """Seconds left until ``deadline`` (None: no limit); TimeoutError when none are."""
    if deadline is None:
        return None
    left = deadline - time.monotonic()
    if left <= 0:
        raise TimeoutError("no complete message before the deadline")
    return left


# -- structured text ------------------------------------------------------------------------


def to_json(value: Any) -> str:
    """``value`` (the open request's arguments: YAML-like data, numpy numbers) as JSON."""
    return json.dumps(value, default=_plain, allow_nan=True)


def _plain(value: Any) -> Any:
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    for method in ("tolist", "item"):  # numpy arrays and scalars
        if callable(getattr(value, method, None)):
            return getattr(value, method)()
    raise TypeError(f"{type(value).__name__} cannot be sent to the FMU's process")


def from_json(text: str) -> Any:
    """The data in JSON ``text``; ProtocolError when it is not JSON (or nests too deeply)."""
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ProtocolError(f"text that is not valid JSON ({type(exc).__name__})") from None


def printable(text: str) -> str:
    """``text`` with control characters (but newlines and tabs) written as escapes.

    Text from the child ends up on the user's terminal: an escape sequence must
    not reach it as one.
    """
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() or c in "\n\t" else _escape(c) for c in text)


def _escape(c: str) -> str:
    return f"\\x{ord(c):02x}" if ord(c) < 256 else f"\\u{ord(c):04x}"


# -- errors across the boundary -------------------------------------------------------------

#: The error classes the parent rebuilds as themselves; any other is a SimulationError.
ERROR_CLASSES: dict[str, type[Exception]] = {
    cls.__name__: cls
    for cls in (
        FMUError,
        FMUValueError,
        FMUSolverError,
        FMUFileError,
        SimulationError,
        ParameterError,
        DiagramError,
    )
}
#: The attributes an error may carry across, and their types.
_FIELDS: dict[str, tuple[type, ...]] = {"fmu": (str,), "call": (str,), "status": (int,)}
#: Most log messages an FMUError may carry.
MAX_LOG = 64


def shortened(text: str, limit: int = MAX_TEXT // 16) -> str:
    """``text`` cut to ``limit`` characters, so that an error's JSON (at most 6 bytes a
    character, with its log) stays within :data:`MAX_TEXT`."""
    return text if len(text) <= limit else text[: limit - 20] + " ... (shortened)"


def error_text(exc: BaseException) -> str:
    """The JSON text that carries ``exc`` to the parent: class, message, simple attributes."""
    name = type(exc).__name__
    if name not in ERROR_CLASSES or type(exc) is not ERROR_CLASSES[name]:
        message = shortened(f"{name}: {exc}")
        return json.dumps({"class": "SimulationError", "message": message})
    fields: dict[str, Any] = {}
    for field, types in _FIELDS.items():
        value = getattr(exc, field, None)
        if isinstance(value, types) and not isinstance(value, bool):
            fields[field] = shortened(value, 1000) if isinstance(value, str) else value
    log = getattr(exc, "log", None)
    if isinstance(log, (tuple, list)):
        fields["log"] = [shortened(str(line), 1000) for line in log][-MAX_LOG:]
    return json.dumps({"class": name, "message": shortened(str(exc)), "fields": fields})


def rebuild_error(text: str) -> Exception:
    """The parent's copy of an error the child sent as :func:`error_text`.

    Only the classes of :data:`ERROR_CLASSES` are made, only with the fields
    of ``_FIELDS`` (and ``log``), each of its type; anything else is a
    ProtocolError. The simulator adds the block and the time, as in-process.
    """
    data = from_json(text)
    if not isinstance(data, dict) or not set(data) <= {"class", "message", "fields"}:
        raise ProtocolError("an error that is not an object of class, message and fields")
    name, message, fields = data.get("class"), data.get("message"), data.get("fields", {})
    if name not in ERROR_CLASSES:
        raise ProtocolError(f"an error of class {printable(str(name))[:80]!r}, not one it may send")
    if not isinstance(message, str) or not isinstance(fields, dict):
        raise ProtocolError("an error whose message is not text or whose fields are no object")
    cls = ERROR_CLASSES[name]
    exc = cls.__new__(cls)
    message = printable(message)
    Exception.__init__(exc, message)
    exc.message = message
    for attribute in ("time", "block", "port", "results", "location", *_FIELDS):
        setattr(exc, attribute, None)
    exc.log = ()
    for field, value in fields.items():
        setattr(exc, field, _field(field, value))
    return exc


def _field(field: str, value: Any) -> Any:
    if field == "log":
        if (
            not isinstance(value, list)
            or len(value) > MAX_LOG
            or not all(isinstance(line, str) for line in value)
        ):
            raise ProtocolError(f"an error whose log is not a list of at most {MAX_LOG} texts")
        return tuple(printable(line) for line in value)
    types = _FIELDS.get(field)
    if types is None:
        raise ProtocolError(f"an error with a field {printable(field)[:40]!r} it may not send")
    if not isinstance(value, types) or isinstance(value, bool):
        raise ProtocolError(f"an error whose {field} is a {type(value).__name__}")
    return printable(value) if isinstance(value, str) else value
