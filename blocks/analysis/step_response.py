"""The unit step response of an LTI block, as written and as simulated.

One computation serves the step figure and ``blocks analyze --json``: the
horizon is 8 time constants of the slowest pole (at least 20 samples, at most
20,000); the written (continuous) response is taken on 800 points, the
simulated one at the block's samples (held between them), or on the same 800
points for a continuous block.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from blocks.analysis.channels import channel_system
from blocks.analysis.lti_report import ChannelReport, LTIReport


@dataclass
class ChannelStep:
    """One channel's step response: ``written`` is None for a block given a discrete system."""

    channel: ChannelReport
    written: np.ndarray | None
    simulated: np.ndarray


@dataclass
class StepResponse:
    """The times (s) of the written and of the simulated responses, and every channel's."""

    t_written: np.ndarray
    t_simulated: np.ndarray
    channels: list[ChannelStep]

    def to_json(self) -> dict:
        """Times in s and responses in the output's unit per unit of the input, per channel."""
        return {
            "t_written": self.t_written.tolist(),
            "t_simulated": self.t_simulated.tolist(),
            "channels": [
                {
                    "input": c.channel.channel.input_name,
                    "output": c.channel.channel.output_name,
                    "written": None if c.written is None else c.written.tolist(),
                    "simulated": c.simulated.tolist(),
                }
                for c in self.channels
            ],
        }


def step_response(report: LTIReport, channels: list[ChannelReport] | None = None) -> StepResponse:
    """The unit step response of ``channels`` (default: every non-zero channel) of the block."""
    slowest = min(
        (abs(m.s.real) for m in report.simulated_modes if np.isfinite(m.s.real) and m.s.real),
        default=1.0,
    )
    if report.continuous:  # simulated as written: the same grid
        t_d = t_c = np.linspace(0.0, 8.0 / slowest, 800)
    else:
        horizon = min(max(8.0 / slowest, 20 * report.dt), 20000 * report.dt)  # s
        n = max(round(horizon / report.dt), 2)
        t_d = np.arange(n + 1) * report.dt
        t_c = np.linspace(0.0, t_d[-1], 800)
    out = []
    for ch in report.channels if channels is None else channels:
        written = None
        if report.written is not None:
            resp = control.step_response(channel_system(report.written, ch.channel), t_c)
            written = np.asarray(np.squeeze(resp.outputs), dtype=float)
        resp = control.step_response(channel_system(report.simulated, ch.channel), t_d)
        out.append(ChannelStep(ch, written, np.asarray(np.squeeze(resp.outputs), dtype=float)))
    return StepResponse(t_c, t_d, out)
