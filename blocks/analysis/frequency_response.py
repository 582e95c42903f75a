"""The frequency response of an LTI block, as written and as simulated, up to Nyquist.

One computation serves the Bode figure and ``blocks analyze --json``: the
frequency grid runs from a hundredth of the slowest pole's rate to the Nyquist
frequency π/T (rad/s), and each non-zero channel gets its complex response as
written (continuous, at s = jω) and as simulated (discrete, at z = e^{jωT}).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from blocks.analysis.channels import channel_system
from blocks.analysis.lti_report import ChannelReport, LTIReport

#: Frequencies of the grid, log-spaced.
POINTS = 600


@dataclass
class ChannelResponse:
    """One channel's response on the grid: ``written`` is None for a discrete system."""

    channel: ChannelReport
    written: np.ndarray | None
    simulated: np.ndarray


@dataclass
class FrequencyResponse:
    """The grid ``omega`` (rad/s) and every channel's response on it."""

    omega: np.ndarray
    channels: list[ChannelResponse]

    def to_json(self) -> dict:
        """Magnitudes in dB and unwrapped phases in degrees, per channel."""
        return {
            "omega": self.omega.tolist(),
            "channels": [
                {
                    "input": c.channel.channel.input_name,
                    "output": c.channel.channel.output_name,
                    "written": None if c.written is None else _bode_json(c.written),
                    "simulated": _bode_json(c.simulated),
                }
                for c in self.channels
            ],
        }


def frequency_response(
    report: LTIReport, channels: list[ChannelReport] | None = None, points: int = POINTS
) -> FrequencyResponse:
    """The response of ``channels`` (default: every non-zero channel) of ``report``'s block."""
    top = report.top_frequency
    reference = report.written if report.written is not None else report.simulated
    low = _lowest_frequency(reference, report.dt, top)
    omega = np.logspace(np.log10(low), np.log10(top), points)
    out = []
    for ch in report.channels if channels is None else channels:
        written = None
        if report.written is not None:
            written = response(channel_system(report.written, ch.channel), omega)
        out.append(
            ChannelResponse(
                ch, written, response(channel_system(report.simulated, ch.channel), omega)
            )
        )
    return FrequencyResponse(omega, out)


def response(system: control.StateSpace, omega: np.ndarray) -> np.ndarray:
    """H(jω) of a continuous SISO system, or H(e^{jωT}) of a discrete one, on ``omega``."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    discrete = control.isdtime(system, strict=True)
    points = np.exp(1j * omega * system.dt) if discrete else 1j * omega
    n = A.shape[0]
    out = np.empty(points.size, dtype=complex)
    for k, p in enumerate(points):
        out[k] = (C @ np.linalg.solve(p * np.eye(n) - A, B) + D)[0, 0] if n else D[0, 0]
    return out


def magnitude_db(h: np.ndarray) -> np.ndarray:
    """|h| in dB (−inf where h is 0)."""
    with np.errstate(divide="ignore"):
        return 20 * np.log10(np.abs(h))


def phase_deg(h: np.ndarray) -> np.ndarray:
    """The phase of h in degrees, unwrapped along the grid."""
    return np.degrees(np.unwrap(np.angle(h)))


def _bode_json(h: np.ndarray) -> dict:
    db = magnitude_db(h)
    return {
        "magnitude_db": [float(x) if np.isfinite(x) else None for x in db],
        "phase_deg": phase_deg(h).tolist(),
    }


def _lowest_frequency(reference, dt: float, top: float) -> float:
    rates = [abs(p) for p in np.atleast_1d(reference.poles()) if abs(p) > 0]
    if control.isdtime(reference, strict=True):
        logs = [abs(np.log(p)) for p in np.atleast_1d(reference.poles()) if p != 0]
        rates = [r / dt for r in logs if r > 0]  # z = 1 (an integrator) has no rate
    low = min(rates, default=1.0) / 100
    return max(min(low, top / 1e3), 1e-6)
