"""The child process of an isolated fmu block: one FMURun, driven over a socket.

Started as ``python -m fmu.isolation.server FD`` by
:class:`~fmu.isolation.client.IsolatedRun`, with FD its end of a socket pair.
It reads the FMU's specification from the block's parameters (the same archive
checks and description as the parent), then answers ``prepare``, ``output``,
``update`` and ``close`` until the parent closes the socket. Its unpacked folder
carries its own pid; when it dies the parent removes it.
"""

from __future__ import annotations

import signal
import socket
import sys

from blocks.errors import StopRequested
from fmu.isolation.protocol import (
    CLOSE,
    OPEN,
    OUTPUT,
    PREPARE,
    UPDATE,
    UPDATE_AND_READ,
    Wire,
    error_answer,
)
from fmu.run import FMURun
from fmu.spec import read_spec


def serve(conn: Wire) -> None:
    """Answer the parent's requests until it says close or goes away."""
    run: FMURun | None = None
    try:
        while True:
            try:
                operation, args = conn.recv()
            except (EOFError, OSError):
                return
            try:
                if operation == OUTPUT:
                    answer = ("ok", run.output(*args))
                elif operation == UPDATE:
                    answer = ("ok", run.update(*args))
                elif operation == UPDATE_AND_READ:
                    answer = ("ok", update_and_read(run, *args))
                elif operation == PREPARE:
                    answer = ("ok", run.prepare())
                elif operation == OPEN:
                    run = FMURun(read_spec(**args))
                    answer = ("ok", None)
                elif operation == CLOSE:
                    conn.send(("ok", None))
                    return
                else:
                    answer = error_answer(ValueError(f"unknown request {operation!r}"))
            except StopRequested as stop:
                answer = ("stop", stop.reason)
            except Exception as exc:
                answer = error_answer(exc)
            conn.send(answer)
    finally:
        if run is not None:
            run.close()


def update_and_read(run: FMURun, t: float, state: tuple, inputs, t_next: float) -> tuple:
    """The next state, and the outputs at the next hit ``t_next`` (s), or None if reading failed.

    Only for FMUs whose outputs depend on no input: the outputs at ``t_next`` do
    not depend on the inputs there. A failed read is left for the parent's own
    ``output`` call at ``t_next``, which then raises it where it belongs.
    """
    new_state = run.update(t, state, inputs)
    try:
        return new_state, run.output(t_next, new_state, inputs)
    except Exception:
        return new_state, None


def main(argv: list[str]) -> int:
    """Entry point: serve on the socket whose file descriptor is ``argv[0]``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    conn = Wire(socket.socket(fileno=int(argv[0])))
    try:
        serve(conn)
    finally:
        conn.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
