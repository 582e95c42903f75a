"""The recorder: a sink that logs the signals wired to it, at its sample time.

The scheduler reads a recorder's inputs after the outputs of a tick are
computed and before the updates, so a recorded row at time t holds exactly the
values the blocks saw at t. Results name each signal by its source,
``block.port``.
"""

from __future__ import annotations

from collections.abc import Sequence

from blocks.engine.block import Block, Port
from blocks.errors import ParameterError


class Recorder(Block):
    """Logs its inputs at every hit.

    Parameters
    ----------
    signals
        The names the recorded signals go by in the results, one per input
        port, usually the source ``block.port``.
    widths
        The width of each signal.
    dt
        Sample period in seconds; None records at every base step.
    """

    type_name = "recorder"

    def __init__(
        self, signals: Sequence[str], widths: Sequence[int], dt: float | None = None
    ) -> None:
        if len(signals) != len(widths):
            raise ParameterError(f"recorder: {len(signals)} signals but {len(widths)} widths")
        if len(set(signals)) != len(signals):
            raise ParameterError("recorder: a signal is listed twice")
        self.signals = list(signals)
        self.widths = [int(w) for w in widths]
        self.dt = dt
        ports = [
            Port(f"in{i}", w, description=s)
            for i, (s, w) in enumerate(zip(signals, widths, strict=True))
        ]
        super().__init__(inputs=ports, outputs=(), feedthrough=False, sample_time=dt)

    def output(self, t, state, inputs):
        """A recorder has no outputs."""
        return ()
