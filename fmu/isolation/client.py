"""The parent's side of an isolated fmu block: forward each call, check each answer, bound the wait.

:class:`IsolatedRun` has the interface of :class:`~fmu.run.FMURun` (``prepare``,
``output``, ``update``, ``close``). Its child process starts at the first call
of a run (or at ``prepare``); each call is one round trip over a socket pair in
the data-only format of :mod:`fmu.isolation.protocol`. An FMU whose outputs
depend on no input (a plant: ``dependencies=""``) costs one round trip per
step: the answer to ``update`` carries the outputs at the next hit, which
``output`` then returns.

The child runs the FMU's code, so its answers are untrusted: each must be of a
kind the call expects, about the step asked for, with exactly the outputs'
count of values. When the child dies (a segfault, an abort, an ``exit`` inside
the FMU), does not answer within ``timeout`` seconds, or sends anything else,
it is killed, the call raises :class:`~fmu.errors.FMUCrashError` (or
:class:`~fmu.errors.FMUProtocolError`) saying which, the FMU is not called
again in that run, and the child's unpacked folder is removed. A signal that
stops the run while the parent waits (Ctrl-C, SIGTERM: a KeyboardInterrupt)
kills the child too. The next run (from n = 0) starts a new child.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from blocks.errors import ParameterError, SimulationError, StopRequested
from fmu.errors import FMUCrashError, FMUProtocolError
from fmu.isolation.protocol import (
    CLOSE,
    DONE,
    ERROR,
    MAX_TEXT,
    OPEN,
    OUTPUT,
    OUTPUTS,
    PREPARE,
    STEPPED,
    STEPPED_AND_READ,
    STOP,
    UPDATE,
    UPDATE_AND_READ,
    Message,
    ProtocolError,
    Wire,
    encode,
    printable,
    rebuild_error,
    to_json,
)
from fmu.run import check_single_member
from fmu.scratch import remove_folders_of
from fmu.spec import FMUSpec

#: The command that starts the child; the descriptor of its end of the socket pair is appended.
SERVER_COMMAND = (sys.executable, "-m", "fmu.isolation.server")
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
#: The answers each request may have (a stop request or an error besides, where marked).
_DONE_OR_ERROR = frozenset({DONE, ERROR})
_OUTPUT_ANSWERS = frozenset({OUTPUTS, STOP, ERROR})
_UPDATE_ANSWERS = frozenset({STEPPED, STOP, ERROR})
_UPDATE_AND_READ_ANSWERS = frozenset({STEPPED, STEPPED_AND_READ, STOP, ERROR})
_CLOSE_ANSWERS = frozenset({DONE})


class IsolatedRun:
    """An fmu block's FMU run in a child process; its crash, hang or bad answer is a located error.

    Parameters
    ----------
    spec
        What the parent read from the archive (ports and messages; the child reads it again).
    parameters
        The block's constructor arguments, from which the child rebuilds ``spec``.
    timeout
        Seconds each call may take before the child is killed.
    """

    def __init__(self, spec: FMUSpec, parameters: dict[str, Any], timeout: float) -> None:
        self.label = spec.label
        self.timeout = float(timeout)
        try:
            self.arguments = to_json({name: parameters[name] for name in _SPEC_PARAMETERS})
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"fmu: a parameter the FMU's process cannot take: {exc}") from None
        self.process: subprocess.Popen | None = None
        self.conn: Wire | None = None
        self.broken: str | None = None  # why the child is gone, for later calls of the run
        self.closed = False
        self.dt = spec.dt
        self.n_outputs = sum(m.port.width for m in spec.outputs)
        self.split = _splitter([m.port.width for m in spec.outputs])
        #: Outputs depend on no input: ``update`` brings the next outputs along.
        self.read_ahead = not any(spec.feedthrough.values())
        self.ahead: tuple | None = None  # (n, outputs at step n)

    # -- the block's calls --------------------------------------------------------------------

    def prepare(self) -> None:
        """Start the child and have it unpack the FMU and load its binary."""
        self._ask(encode(PREPARE), _DONE_OR_ERROR, "prepare", None)

    def output(self, t: float, state: tuple, inputs: Sequence) -> tuple:
        """The outputs at ``t`` (s), computed by the child (or brought by the last update)."""
        n = state[0]
        ahead, self.ahead = self.ahead, None
        if ahead is not None and ahead[0] == n and self.broken is None:
            return ahead[1]
        request = self._request(OUTPUT, n, t, 0.0, inputs)
        answer = self._ask(request, _OUTPUT_ANSWERS, "output", t, n)
        self._expect(answer, n, self.n_outputs, "output", t)
        return self.split(answer.values)

    def update(self, t: float, state: tuple, inputs: Sequence) -> tuple:
        """The next state, after the child stepped the FMU from ``t`` (s)."""
        n = state[0]
        if not self.read_ahead:
            request = self._request(UPDATE, n, t, 0.0, inputs)
            answer = self._ask(request, _UPDATE_ANSWERS, "update", t, n)
            self._expect(answer, n + 1, 0, "update", t)
            return (n + 1,)
        request = self._request(UPDATE_AND_READ, n, t, t + self.dt, inputs)
        answer = self._ask(request, _UPDATE_AND_READ_ANSWERS, "update", t, n)
        if answer.kind == STEPPED_AND_READ:
            self._expect(answer, n + 1, self.n_outputs, "update", t)
            self.ahead = (n + 1, self.split(answer.values))
        else:
            self._expect(answer, n + 1, 0, "update", t)
        return (n + 1,)

    def close(self) -> None:
        """End the child (asking first, killing if it does not go) and remove its folder."""
        self.closed = True
        self._end(ask=True)

    # -- one round trip -----------------------------------------------------------------------

    def _request(self, kind: int, n: int, t: float, t_next: float, inputs: Sequence) -> bytes:
        flat = [x for u in inputs for x in u]
        try:
            return encode(kind, n, t, t_next, flat)
        except TypeError:  # a members run's per-member values, or something else than numbers
            check_single_member(self.label, inputs)
            raise SimulationError(
                f"FMU {self.label}: an input is not a number: {flat!r:.200}"
            ) from None

    def _ask(
        self, request: bytes, kinds: frozenset[int], call: str, t: float | None, n: int = 0
    ) -> Message:
        if self.closed:
            raise SimulationError(f"FMU {self.label}: the block was closed (close() was called)")
        if self.broken is not None:
            if n != 0:
                raise FMUCrashError(self.label, call, f"{self.broken} (earlier in this run)")
            self.broken = None  # a new run: a new child
        if self.conn is None:
            self._start(call, t)
        answer = self._round_trip(request, kinds, call, t, self.timeout)
        if answer.kind == STOP:
            raise StopRequested(printable(answer.text))
        if answer.kind == ERROR:
            raise self._error(answer, call, t)
        return answer

    def _error(self, answer: Message, call: str, t: float | None) -> Exception:
        """The error an ERROR answer carries, or the violation it is (then the child is killed)."""
        try:
            return rebuild_error(answer.text)
        except ProtocolError as exc:
            return self._violation(call, t, str(exc))

    def _expect(self, answer: Message, n: int, count: int, call: str, t: float) -> None:
        """Refuse an answer about another step than ``n`` or with another count of values."""
        if answer.n != n or len(answer.values) != count or answer.text:
            raise self._violation(
                call,
                t,
                f"an answer '{answer.name}' for step {answer.n} with {len(answer.values)} values"
                f"{' and text' if answer.text else ''} where step {n} with {count} was expected",
            )

    def _round_trip(
        self, request: bytes, kinds: frozenset[int], call: str, t: float | None, timeout: float
    ) -> Message:
        try:
            return self.conn.ask(request, timeout, kinds, self.n_outputs, MAX_TEXT)
        except TimeoutError:
            self._end(ask=False, kill=True)
            what = f"did not answer within {timeout:g} s and was killed"
            raise self._crash(call, t, what) from None
        except ProtocolError as exc:
            raise self._violation(call, t, str(exc)) from None
        except (EOFError, OSError):
            how = self._end(ask=False)
            raise self._crash(call, t, how) from None
        except BaseException:  # Ctrl-C or SIGTERM while waiting: the run stops, so does the child
            self._end(ask=False, kill=True)
            self.broken = f"the FMU's process was killed when the run was stopped in {call}()"
            raise

    def _crash(self, call: str, t: float | None, what: str) -> FMUCrashError:
        self.broken = f"the FMU's process (isolated) {what} in {call}(){_at(t)}"
        return FMUCrashError(self.label, call, self.broken)

    def _violation(self, call: str, t: float | None, what: str) -> FMUProtocolError:
        """Kill the child that sent ``what`` (no answer of it can be trusted after that)."""
        self._end(ask=False, kill=True)
        self.broken = (
            f"the FMU's process (isolated) sent {what} in {call}(){_at(t)}; it was killed "
            "(nothing it sent was used)"
        )
        return FMUProtocolError(self.label, call, self.broken)

    # -- the child ----------------------------------------------------------------------------

    def _start(self, call: str, t: float | None) -> None:
        parent, child = socket.socketpair()
        env = dict(os.environ)
        env["TMPDIR"] = tempfile.gettempdir()  # where the parent sweeps its dead children's folders
        roots = {str(Path(__file__).resolve().parents[2])}  # where fmu and blocks are found
        env["PYTHONPATH"] = os.pathsep.join([*roots, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        try:
            self.process = subprocess.Popen(
                [*SERVER_COMMAND, str(child.fileno())],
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
        timeout = max(self.timeout, START_TIMEOUT)
        answer = self._round_trip(
            encode(OPEN, text=self.arguments), _DONE_OR_ERROR, "start", t, timeout
        )
        if answer.kind == ERROR:
            error = self._error(answer, "start", t)
            self._end(ask=True)
            raise error

    def _end(self, ask: bool, kill: bool = False) -> str:
        """Stop the child; returns how it ended (``"was killed by SIGSEGV (...)"``).

        ``ask``: send it ``close`` first; ``kill``: kill it at once (it hangs, or lies).
        """
        process, conn = self.process, self.conn
        self.process = self.conn = None
        if process is None:
            return "is not running"
        if ask and conn is not None and process.poll() is None:
            with contextlib.suppress(EOFError, OSError, ProtocolError):  # and TimeoutError
                conn.ask(encode(CLOSE), CLOSE_TIMEOUT, _CLOSE_ANSWERS, 0, 0)
        if conn is not None:
            conn.close()
        if kill and process.poll() is None:
            process.kill()
        try:
            code = process.wait(CLOSE_TIMEOUT if ask else 1.0)
            how = _ended(code)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            how = "closed its connection but did not exit, and was killed"
        remove_folders_of(process.pid)
        return how


def _at(t: float | None) -> str:
    return f" at t = {t:g} s" if t is not None else ""


def _ended(code: int) -> str:
    """How a process ended, from its return code (negative: the signal that killed it)."""
    if code < 0:
        try:
            name = signal.Signals(-code).name
            text = signal.strsignal(-code) or name
        except ValueError:
            name = text = f"signal {-code}"
        return f"was killed by {name} ({text.lower()})"
    return f"exited with status {code}"


def _splitter(widths: list[int]) -> Callable[[Sequence[float]], tuple]:
    """``split(values)``: the flat output values as one tuple per output port."""
    if len(widths) == 1:
        return lambda values: (tuple(values),)
    bounds, lo = [], 0
    for width in widths:
        bounds.append((lo, lo + width))
        lo += width
    return lambda values: tuple([tuple(values[a:b]) for a, b in bounds])
