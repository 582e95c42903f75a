"""A plain-text progress bar on stderr for runs that take more than about a second."""

from __future__ import annotations

import sys
import time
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
        if self.tty:
            self.stream.write("\r" + text)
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
