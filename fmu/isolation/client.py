"""The parent's side of an isolated fmu block: forward each call, wait a bounded time.

:class:`IsolatedRun` has the interface of :class:`~fmu.run.FMURun` (``prepare``,
``output``, ``update``, ``close``). Its child process starts at the first call
of a run (or at ``prepare``); each call is one round trip over a socket pair.
An FMU whose outputs depend on no input (a plant: ``dependencies=""``) costs one
round trip per step: the answer to ``update`` carries the outputs at the next
hit, which ``output`` then returns. When the child dies (a segfault, an abort,
an ``exit`` inside the FMU) or does not answer within ``timeout`` seconds (it is
then killed), the call raises :class:`~fmu.errors.FMUCrashError` saying which,
and the child's unpacked folder is removed. The next run (from n = 0) starts a new child.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from blocks.errors import SimulationError, StopRequested
from fmu.errors import FMUCrashError
from fmu.isolation.protocol import (
    CLOSE,
    OPEN,
    OUTPUT,
    PREPARE,
    UPDATE,
    UPDATE_AND_READ,
    Wire,
    rebuild_error,
)
from fmu.scratch import remove_folders_of
from fmu.spec import FMUSpec

#: Seconds the child may take to start Python and read the FMU's description.
START_TIMEOUT = 60.0
#: Seconds the child may take to close before it is killed.
CLOSE_TIMEOUT = 5.0
#: The block parameters the child needs to read the FMU's spec again (``read_spec``'s).
_SPEC_PARAMETERS = (
    "path",
    "dt",
    "inputs",
    "outputs",
    "start_values",
    "interface",
    "substeps",
    "solver",
    "rtol",
    "atol",
)


class IsolatedRun:
    """An fmu block's FMU run in a child process; a crash or a hang there is a located error.

    Parameters
    ----------
    spec
        What the parent read from the archive (for messages; the child reads it again).
    parameters
        The block's constructor arguments, from which the child rebuilds ``spec``.
    timeout
        Seconds each call may take before the child is killed.
    """

    def __init__(self, spec: FMUSpec, parameters: dict[str, Any], timeout: float) -> None:
        self.label = spec.label
        self.timeout = float(timeout)
        self.arguments = {name: parameters[name] for name in _SPEC_PARAMETERS}
        self.process: subprocess.Popen | None = None
        self.conn: Wire | None = None
        self.broken: str | None = None  # why the child is gone, for later calls of the run
        self.closed = False
        self.dt = spec.dt
        #: Outputs depend on no input: ``update`` brings the next outputs along.
        self.read_ahead = not any(spec.feedthrough.values())
        self.ahead: tuple | None = None  # (n, outputs at step n)

    # -- the block's calls --------------------------------------------------------------------

    def prepare(self) -> None:
        """Start the child and have it unpack the FMU and load its binary."""
        self._ask(PREPARE, (), "prepare", None)

    def output(self, t: float, state: tuple, inputs: Sequence) -> tuple:
        """The outputs at ``t`` (s), computed by the child (or brought by the last update)."""
        ahead, self.ahead = self.ahead, None
        if ahead is not None and ahead[0] == state[0] and self.broken is None:
            return ahead[1]
        return self._ask(OUTPUT, (t, state, _plain(inputs)), "output", t, state[0])

    def update(self, t: float, state: tuple, inputs: Sequence) -> tuple:
        """The next state, after the child stepped the FMU from ``t`` (s)."""
        args = (t, state, _plain(inputs))
        if not self.read_ahead:
            return self._ask(UPDATE, args, "update", t, state[0])
        new_state, outputs = self._ask(UPDATE_AND_READ, (*args, t + self.dt), "update", t, state[0])
        if outputs is not None:
            self.ahead = (new_state[0], outputs)
        return new_state

    def close(self) -> None:
        """End the child (asking first, killing if it does not go) and remove its folder."""
        self.closed = True
        self._end(ask=True)

    # -- the child ----------------------------------------------------------------------------

    def _ask(self, operation: str, args: tuple, call: str, t: float | None, n: int = 0) -> Any:
        if self.closed:
            raise SimulationError(f"FMU {self.label}: the block was closed (close() was called)")
        if self.broken is not None:
            if n != 0:
                raise FMUCrashError(self.label, call, f"{self.broken} (earlier in this run)")
            self.broken = None  # a new run: a new child
        if self.conn is None:
            self._start()
        return self._round_trip(operation, args, call, t, self.timeout)

    def _round_trip(self, operation, args, call, t, timeout) -> Any:
        conn = self.conn
        try:
            conn.send((operation, args))
            answer = conn.recv(timeout)
        except TimeoutError:
            self._end(ask=False, kill=True)
            raise self._crash(
                call, t, f"did not answer within {timeout:g} s and was killed"
            ) from None
        except (EOFError, OSError):
            how = self._end(ask=False)
            raise self._crash(call, t, how) from None
        except BaseException:  # Ctrl-C while waiting: the answer would come out of turn
            self._end(ask=False, kill=True)
            raise
        if answer[0] == "ok":
            return answer[1]
        if answer[0] == "stop":
            raise StopRequested(answer[1])
        raise rebuild_error(*answer[1:])

    def _crash(self, call: str, t: float | None, what: str) -> FMUCrashError:
        where = f" at t = {t:g} s" if t is not None else ""
        self.broken = f"the FMU's process (isolate: true) {what} in {call}(){where}"
        return FMUCrashError(self.label, call, self.broken)

    def _start(self) -> None:
        parent, child = socket.socketpair()
        env = dict(os.environ)
        env["TMPDIR"] = tempfile.gettempdir()  # where the parent sweeps its dead children's folders
        roots = {str(Path(__file__).resolve().parents[2])}  # where fmu and blocks are found
        env["PYTHONPATH"] = os.pathsep.join([*roots, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "fmu.isolation.server", str(child.fileno())],
                pass_fds=(child.fileno(),),
                stdin=subprocess.DEVNULL,
                env=env,
                start_new_session=True,  # the terminal's Ctrl-C goes to the parent only
            )
        except OSError as exc:
            parent.close()
            raise SimulationError(f"FMU {self.label}: cannot start its process: {exc}") from exc
        finally:
            child.close()
        self.conn = Wire(parent)
        self._round_trip(OPEN, self.arguments, "start", None, max(self.timeout, START_TIMEOUT))

    def _end(self, ask: bool, kill: bool = False) -> str:
        """Stop the child; returns how it ended (``"was killed by SIGSEGV (...)"``).

        ``ask``: send it ``close`` first; ``kill``: kill it at once (it hangs).
        """
        process, conn = self.process, self.conn
        self.process = self.conn = None
        if process is None:
            return "is not running"
        if ask and conn is not None and process.poll() is None:
            try:
                conn.send((CLOSE, ()))
                conn.recv(CLOSE_TIMEOUT)
            except (EOFError, OSError):  # TimeoutError is an OSError
                pass
        if conn is not None:
            conn.close()
        if kill and process.poll() is None:
            process.kill()
        try:
            code = process.wait(CLOSE_TIMEOUT if ask else 1.0)
        except subprocess.TimeoutExpired:
            process.kill()
            code = process.wait()
        remove_folders_of(process.pid)
        return _ended(code)


def _ended(code: int) -> str:
    if code < 0:
        try:
            name = signal.Signals(-code).name
            text = signal.strsignal(-code) or name
        except ValueError:
            name = text = f"signal {-code}"
        return f"was killed by {name} ({text.lower()})"
    return f"exited with status {code}"


def _plain(inputs: Sequence) -> list:
    """The inputs as lists of components (tuples, lists or numpy arrays from the engine)."""
    return [tuple(u) for u in inputs]
