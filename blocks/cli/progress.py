"""A run's progress on the command line: a bar on stderr, and the signals that stop it.

The bar appears for runs that take more than about a second. :class:`StopSignals`
makes SIGTERM (what ``timeout`` and batch schedulers send) stop a run as Ctrl-C
does, at the next tick with the results so far kept, and keeps either signal
from breaking off the save that follows.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from types import FrameType
from typing import TextIO

#: Seconds of wall time before the bar appears (short runs stay silent).
DELAY = 1.0
WIDTH = 30


class ProgressBar:
    """A ``progress(k, n)`` callback for :meth:`Simulator.run`, drawing ``[####----] 40%``.

    On a terminal the bar redraws in place; elsewhere (a log file, a pipe) a
    line is written at each further 25 %.
    """

    def __init__(
        self,
        duration: float,
        stream: TextIO | None = None,
        clock=time.perf_counter,
        delay: float = DELAY,
    ) -> None:
        self.duration = duration
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.delay = delay
        self.started = clock()
        self.shown = False
        self.last_quarter = -1
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, k: int, n: int) -> None:
        elapsed = self.clock() - self.started
        if elapsed < self.delay or n <= 0:
            return
        fraction = min(1.0, k / n)
        remaining = elapsed * (1 - fraction) / fraction if fraction > 0 else float("inf")
        text = (
            f"[{'#' * round(WIDTH * fraction):<{WIDTH}}] {fraction:4.0%}  "
            f"t = {fraction * self.duration:.3g} of {self.duration:.3g} s, "
            f"{remaining:.{1 if remaining < 10 else 0}f} s to go"
        )
        self.show(text, fraction)

    def show(self, text: str, fraction: float, clear: str = "") -> None:
        """Draw the bar's ``text``: in place on a terminal (then ``clear``, e.g. the ANSI
        erase-to-end-of-line), else as a line at each further 25 % of ``fraction``."""
        if self.tty:
            self.stream.write("\r" + text + clear)
            self.shown = True
        else:
            quarter = int(fraction * 4)
            if quarter > self.last_quarter:
                self.last_quarter = quarter
                self.stream.write(text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        """End the bar's line (on a terminal)."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


class StopSignals:
    """SIGINT and SIGTERM as requests to stop the run, in a ``with`` block.

    Until the run's last tick a signal raises KeyboardInterrupt, which the
    simulator turns into results marked ``interrupted`` at the tick it is in
    (and which, before the run, ends the command). From the last tick on, while
    the results are saved, the first signal is only noted in :attr:`received`,
    so that the save is not broken off; a second one (Ctrl-C again) raises
    KeyboardInterrupt, abandoning the save (which leaves the old results whole).
    Outside the main thread (where Python delivers signals) nothing is installed.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received: int | None = None
        self._deferring = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc_info: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        first = self.received is None
        if first:
            self.received = signum
        if not self._deferring or not first:
            raise KeyboardInterrupt
        name = signal.Signals(signum).name
        note = f"blocks run: {name}: saving the results first (again to abandon the save)\n"
        os.write(2, note.encode())  # a signal handler must not use sys.stderr's buffer

    def watch(self, progress: Callable[[int, int], None]) -> Callable[[int, int], None]:
        """``progress`` wrapped to defer signals from the run's last tick on.

        It also raises the KeyboardInterrupt of a signal that was received but lost: a
        handler that runs inside a garbage collector's callback or a ``__del__`` raises
        into code that can only print it ("Exception ignored in ..."), so the run would go
        on; the next report (every chunk of ticks) stops it instead.
        """

        def call(k: int, n: int) -> None:
            if self.received is not None and not self._deferring:
                raise KeyboardInterrupt
            if k >= n:
                self._deferring = True
            progress(k, n)

        return call

    def defer(self) -> None:
        """The run has ended: from here a signal is only noted, and the save goes on."""
        self._deferring = True

    @property
    def name(self) -> str:
        """The signal received, as ``SIGTERM``, or ``""``."""
        return signal.Signals(self.received).name if self.received is not None else ""


def run_stoppably(command: str, work: Callable[[StopSignals], int]) -> int:
    """``work(stop)`` with SIGINT and SIGTERM as requests to stop; its exit code.

    What ``work`` does not handle itself ends the command: Ctrl-C as
    KeyboardInterrupt (exit 130), SIGTERM with a line saying that nothing was
    written, exit 143.
    """
    from blocks.cli.main import EXIT_TERMINATED

    with StopSignals() as stop:
        try:
            return work(stop)
        except KeyboardInterrupt:
            if stop.received == signal.SIGTERM:
                note = f"blocks {command}: terminated by SIGTERM; nothing was written"
                print(note, file=sys.stderr)
                return EXIT_TERMINATED
            raise
