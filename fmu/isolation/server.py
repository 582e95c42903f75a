"""The child process of an isolated fmu block: one FMURun, driven over a socket.

Started as ``python -m fmu.isolation.server FD`` by
:class:`~fmu.isolation.client.IsolatedRun`, with FD its end of a socket pair.
It reads the FMU's specification from the block's parameters (the same archive
checks and description as the parent), then answers ``prepare``, ``output``,
``update`` and ``close`` (:mod:`fmu.isolation.protocol`) until the parent
closes the socket. Its unpacked folder carries its own pid; when it dies the
parent removes it.

SIGINT and SIGTERM are the parent's to handle (it kills the child when it stops
the run), so the child ignores them; it cannot outlive its parent either: a
thread watches the socket and ends the process when the parent's end closes,
even while the FMU hangs in native code.
"""

from __future__ import annotations

import os
import select
import signal
import socket
import sys
import threading
from collections.abc import Sequence

from blocks.errors import StopRequested
from fmu.isolation.protocol import (
    CLOSE,
    DONE,
    ERROR,
    OPEN,
    OUTPUT,
    OUTPUTS,
    PREPARE,
    REQUESTS,
    STEPPED,
    STEPPED_AND_READ,
    STOP,
    UPDATE,
    Message,
    ProtocolError,
    Wire,
    encode,
    error_text,
    from_json,
    shortened,
)
from fmu.run import FMURun
from fmu.scratch import remove_folders_of
from fmu.spec import read_spec

#: Exit status of a child whose parent went away while the FMU was busy.
ORPHANED = 70
#: Seconds the child's main thread has to finish after the parent closed the socket.
GRACE = 2.0


class Server:
    """The requests of one parent, answered with one FMURun."""

    def __init__(self, conn: Wire) -> None:
        self.conn = conn
        self.run: FMURun | None = None
        self.input_widths: list[int] = []

    def serve(self) -> None:
        """Answer the parent's requests until it says close or goes away."""
        try:
            while True:
                try:
                    request = self.conn.recv(None, REQUESTS)
                except (EOFError, OSError, ProtocolError):  # the parent has gone (or is lost)
                    return
                if request.kind == CLOSE:
                    self.conn.send(encode(DONE))
                    return
                self.conn.send(self.answer(request))
        finally:
            if self.run is not None:
                self.run.close()

    def answer(self, request: Message) -> bytes:
        """The bytes of the answer to ``request``: its result, a stop request or the error."""
        try:
            return self._result(request)
        except StopRequested as stop:
            return encode(STOP, text=shortened(stop.reason))
        except Exception as exc:
            return encode(ERROR, text=error_text(exc))

    def _result(self, request: Message) -> bytes:
        kind, n, t = request.kind, request.n, request.t
        if kind == OPEN:
            spec = read_spec(**from_json(request.text))
            self.run = FMURun(spec)
            self.input_widths = [m.port.width for m in spec.inputs]
            return encode(DONE)
        run = self.run
        if run is None:
            raise RuntimeError("the FMU's process was asked to run before it was opened")
        if kind == PREPARE:
            run.prepare()
            return encode(DONE)
        inputs = self._ports(request.values)
        if kind == OUTPUT:
            return encode(OUTPUTS, n, values=_flat(run.output(t, (n,), inputs)))
        (stepped,) = run.update(t, (n,), inputs)
        if kind == UPDATE:
            return encode(STEPPED, stepped)
        # UPDATE_AND_READ, only for FMUs whose outputs depend on no input: the outputs at
        # the next hit do not depend on the inputs there. A failed read is left for the
        # parent's own output call at that hit, which then raises it where it belongs.
        try:
            outputs = run.output(request.t_next, (stepped,), inputs)
        except Exception:
            return encode(STEPPED, stepped)
        return encode(STEPPED_AND_READ, stepped, values=_flat(outputs))

    def _ports(self, values: Sequence[float]) -> list[tuple[float, ...]]:
        """The flat input values as one tuple per input port."""
        ports, lo = [], 0
        for width in self.input_widths:
            ports.append(tuple(values[lo : lo + width]))
            lo += width
        if lo != len(values):
            raise RuntimeError(f"{len(values)} input values where the ports take {lo}")
        return ports


def _flat(ports: Sequence[Sequence[float]]) -> list[float]:
    return [x for port in ports for x in port]


def watch_parent(sock: socket.socket, done: threading.Event) -> None:
    """End this process when the parent's end of ``sock`` closes and serving does not end.

    Runs in a daemon thread: it waits for the hang-up without reading (the
    requests are the main thread's), then gives the main thread :data:`GRACE`
    seconds to finish on its own (it sees the end of the stream when it is idle);
    if it does not, the FMU is stuck: the unpacked folder is removed and the process ends.
    """
    poller = select.poll()
    poller.register(sock.fileno(), getattr(select, "POLLRDHUP", 0))
    while not poller.poll():
        pass
    if not done.wait(GRACE):
        remove_folders_of(os.getpid())
        os._exit(ORPHANED)


def main(argv: list[str]) -> int:
    """Entry point: serve on the socket whose file descriptor is ``argv[0]``."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)
    sock = socket.socket(fileno=int(argv[0]))
    done = threading.Event()
    threading.Thread(target=watch_parent, args=(sock, done), daemon=True).start()
    conn = Wire(sock)
    try:
        Server(conn).serve()
    finally:
        done.set()
        conn.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
