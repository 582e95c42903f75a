"""The messages between an isolated fmu block and its child process, and errors across them.

Requests are ``(operation, arguments)`` tuples, pickled and framed by a 4-byte
length on a socket (:class:`Wire`: one ``sendall`` and two ``recv`` per message,
about half the cost of :mod:`multiprocessing.connection`); answers are
``("ok", value)``, ``("stop", reason)`` for the FMU's request to end the run, or
``("error", class name, message, attributes)``. Errors are rebuilt on the
parent's side as the same class when it is one of blocks' or the fmu package's
(so that messages and types read as in-process), else as a SimulationError.
"""

from __future__ import annotations

import pickle
import socket
import struct
from typing import Any

from blocks import errors as blocks_errors
from blocks.errors import BlocksError, SimulationError
from fmu import errors as fmu_errors

#: Operations the child serves.
OPEN, PREPARE, OUTPUT, UPDATE, CLOSE = "open", "prepare", "output", "update", "close"
#: ``update``, then the outputs at the next hit (for FMUs whose outputs depend on no input).
UPDATE_AND_READ = "update+read"
_HEADER = struct.Struct("!I")
_ATTRIBUTES = ("message", "fmu", "call", "status", "log", "block", "port", "location", "time")


def error_answer(exc: BaseException) -> tuple:
    """The answer that carries ``exc`` to the parent: class name, message, simple attributes."""
    attributes = {}
    for name in _ATTRIBUTES:
        value = getattr(exc, name, None)
        if isinstance(value, (str, int, float, tuple, type(None))):
            attributes[name] = value
    if not isinstance(exc, BlocksError):
        return ("error", "SimulationError", f"{type(exc).__name__}: {exc}", {})
    return ("error", type(exc).__name__, str(exc), attributes)


def rebuild_error(name: str, message: str, attributes: dict[str, Any]) -> Exception:
    """The parent's copy of an error the child raised."""
    cls = getattr(fmu_errors, name, None) or getattr(blocks_errors, name, None)
    if not (isinstance(cls, type) and issubclass(cls, BlocksError)):
        return SimulationError(message)
    exc = cls.__new__(cls)
    Exception.__init__(exc, message)
    exc.__dict__.update(attributes)
    exc.message = attributes.get("message", message) or message
    if isinstance(exc, SimulationError):
        exc.results = None
        exc.time = None  # the simulator locates it, as it does in-process
    return exc


class Wire:
    """Pickled messages over a connected socket, each framed by its length.

    ``recv(timeout)`` raises :class:`TimeoutError` when nothing came within
    ``timeout`` seconds (None: wait forever) and :class:`EOFError` when the
    other side has gone.
    """

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock

    def send(self, message: Any) -> None:
        """Send ``message`` (anything picklable)."""
        data = pickle.dumps(message, pickle.HIGHEST_PROTOCOL)
        self.sock.sendall(_HEADER.pack(len(data)) + data)

    def recv(self, timeout: float | None = None) -> Any:
        """The next message."""
        self.sock.settimeout(timeout)  # a socket raises TimeoutError when it passes
        (size,) = _HEADER.unpack(self._exactly(_HEADER.size))
        return pickle.loads(self._exactly(size))

    def _exactly(self, n: int) -> bytes:
        chunks, left = [], n
        while left:
            chunk = self.sock.recv(left)
            if not chunk:
                raise EOFError("the other side closed the connection")
            chunks.append(chunk)
            left -= len(chunk)
        return chunks[0] if len(chunks) == 1 else b"".join(chunks)

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()
