"""The linear analysis of one LTI block: as written (continuous) and as simulated (discrete).

:func:`analyze_lti` reads an :class:`~blocks.library.lti.LTI` block (or any
subclass, such as the impedance and λ filters) and returns an
:class:`LTIReport`: the modes (pole, ωn, ζ) of the system as written and of the
discretized system the simulator runs, the equivalent s = ln(z)/T of each
discrete pole, and for every non-zero channel its zeros and DC gain. The
report prints as a text table and serializes to JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from blocks.analysis.channels import (
    Channel,
    channel_system,
    channel_zeros,
    component_names,
    dc_gain,
    input_poles,
    nonzero_channels,
)
from blocks.analysis.modes import Mode, clean, format_complex, modes
from blocks.errors import DiagramError
from blocks.library.lti import LTI


@dataclass
class ChannelReport:
    """Zeros (s, then z) and DC gain (written, simulated) of one input-output channel."""

    channel: Channel
    zeros_written: list[complex]
    zeros_simulated: list[complex]
    dc_gain_written: float
    dc_gain_simulated: float


@dataclass
class LTIReport:
    """What an LTI block is, as written and as simulated.

    ``written`` is None when the block was given a discrete system (then it is
    simulated as written). ``dt`` is the block's period in seconds and
    ``method`` its discretization method.
    """

    name: str
    dt: float
    method: str
    written: control.StateSpace | None
    simulated: control.StateSpace
    written_modes: list[Mode]
    simulated_modes: list[Mode]
    channels: list[ChannelReport] = field(default_factory=list)
    poles_by_input: dict[str, list[complex]] = field(default_factory=dict)
    #: The first line of the table (None: that of an LTI block), e.g. a linearization's.
    heading: str | None = None

    @property
    def continuous(self) -> bool:
        """True for a block integrated as written (``method: continuous``): nothing is sampled."""
        return control.isctime(self.simulated, strict=True)

    @property
    def nyquist_frequency(self) -> float:
        """π/T, rad/s: the highest frequency the sampled block can represent (inf: continuous)."""
        return np.inf if self.continuous else np.pi / self.dt

    @property
    def top_frequency(self) -> float:
        """The top of the frequency grid, rad/s: Nyquist, or 100 × the fastest pole (continuous)."""
        if not self.continuous:
            return self.nyquist_frequency
        rates = [abs(p) for p in np.atleast_1d(self.simulated.poles())]
        return 100.0 * max([*rates, 1.0])

    def table(self) -> str:
        """A plain-text report: both pole tables and the channel table."""
        if self.heading is not None:
            header = self.heading
        elif self.continuous:
            header = f"LTI block {self.name!r}: continuous, integrated as written by the solver"
        else:
            header = (
                f"LTI block {self.name!r}: sampled every {self.dt:g} s ({self.method}), "
                f"Nyquist frequency {self.nyquist_frequency:.6g} rad/s"
            )
        lines = [header, ""]
        if self.written_modes or self.written is not None:
            lines.append(
                "As written (continuous):" if self.heading is None else "Poles (continuous):"
            )
            lines.append(f"  {'pole s (1/s)':>28}  {'wn (rad/s)':>12}  {'zeta':>9}")
            for m in self.written_modes:
                lines.append(
                    f"  {format_complex(m.s):>28}  {m.natural_frequency:12.6g}  {m.damping:9.6f}"
                )
            lines.append("")
        if not self.continuous:  # a continuous block is simulated as written: shown above
            lines.append(f"As simulated (discrete, T = {self.dt:g} s):")
            lines.append(
                f"  {'pole z':>28}  {'|z|':>10}  {'equivalent s = ln(z)/T':>28}  "
                f"{'wn (rad/s)':>12}  {'zeta':>9}"
            )
            for m in self.simulated_modes:
                lines.append(
                    f"  {format_complex(m.pole, 10):>28}  {abs(m.pole):10.8f}  "
                    f"{format_complex(m.s):>28}  {m.natural_frequency:12.6g}  {m.damping:9.6f}"
                )
            lines.append("")
        if len(self.poles_by_input) > 1:
            kind = "s" if self.written is not None else "z"
            lines.append(f"Poles ({kind}) seen from each input:")
            for name, poles in self.poles_by_input.items():
                shown = ", ".join(format_complex(p, 6) for p in poles) or "none"
                lines.append(f"  {name:<22}  {shown}")
            lines.append("")
        lines.append("Channels (identically zero ones omitted):")
        if self.written is None or self.continuous:
            lines += self._channel_lines()
            return "\n".join(lines)
        lines.append(
            f"  {'channel':<22}  {'DC gain written':>15}  {'DC gain simulated':>17}  "
            "zeros written (s) | zeros simulated (z)"
        )
        for c in self.channels:
            zw = ", ".join(format_complex(z, 6) for z in c.zeros_written) or "none"
            zs = ", ".join(format_complex(z, 10) for z in c.zeros_simulated) or "none"
            lines.append(
                f"  {c.channel.label:<22}  {c.dc_gain_written:15.6g}  "
                f"{c.dc_gain_simulated:17.6g}  {zw} | {zs}"
            )
        return "\n".join(lines)

    def _channel_lines(self) -> list[str]:
        """The channel table of a system with one form only: discrete as given, or continuous."""
        continuous = self.continuous
        lines = [f"  {'channel':<30}  {'DC gain':>12}  zeros ({'s' if continuous else 'z'})"]
        for c in self.channels:
            zeros = c.zeros_written if continuous else c.zeros_simulated
            gain = c.dc_gain_written if continuous else c.dc_gain_simulated
            shown = ", ".join(format_complex(z, 10) for z in zeros) or "none"
            lines.append(f"  {c.channel.label:<30}  {gain:12.6g}  {shown}")
        return lines

    def to_json(self) -> dict:
        """The report as plain JSON-ready data."""
        return {
            "block": self.name,
            "dt": self.dt,
            "method": self.method,
            "nyquist_frequency": None if self.continuous else self.nyquist_frequency,
            "written": None
            if self.written is None
            else {"poles": [m.to_json(discrete=False) for m in self.written_modes]},
            "simulated": {
                "poles": [m.to_json(discrete=not self.continuous) for m in self.simulated_modes]
            },
            "poles_by_input": {
                name: [[p.real, p.imag] for p in poles]
                for name, poles in self.poles_by_input.items()
            },
            "channels": [
                {
                    "input": c.channel.input_name,
                    "output": c.channel.output_name,
                    "zeros_written": [[z.real, z.imag] for z in c.zeros_written],
                    "zeros_simulated": [[z.real, z.imag] for z in c.zeros_simulated],
                    "dc_gain_written": _finite(c.dc_gain_written),
                    "dc_gain_simulated": _finite(c.dc_gain_simulated),
                }
                for c in self.channels
            ],
        }


def analyze_lti(block: LTI, name: str = "lti") -> LTIReport:
    """The :class:`LTIReport` of ``block`` (an LTI block or subclass), called ``name``."""
    if not isinstance(block, LTI):
        raise DiagramError(
            f"block {name!r} is a {type(block).__name__}, not an LTI block; "
            "linear analysis of a single block needs an LTI block",
            block=name,
        )
    continuous = block.continuous_system
    return system_report(
        name,
        block.simulated_system,  # sampled, or (method continuous) integrated as written
        control.ss(continuous) if continuous is not None else None,
        dt=block.dt,
        method=block.method,
        inputs=component_names(block.input_ports),
        outputs=component_names(block.output_ports),
    )


def system_report(
    name: str,
    simulated: control.StateSpace,
    written: control.StateSpace | None,
    *,
    dt: float,
    method: str,
    inputs: list[str],
    outputs: list[str],
    heading: str | None = None,
) -> LTIReport:
    """The :class:`LTIReport` of a system as simulated (discrete, or continuous) and as written.

    ``written`` is the continuous system a discrete one samples (None: there is
    none); a continuous ``simulated`` is given as its own ``written``. ``inputs``
    and ``outputs`` name the components; ``heading`` replaces the table's first line.
    """
    reference = written if written is not None else simulated
    channels = nonzero_channels(reference, inputs, outputs)
    gains_w = _snap(dc_gain(written)) if written is not None else None
    gains_s = _snap(dc_gain(simulated))
    floor_w = _noise_floor(written) if written is not None else 0.0
    floor_s = _noise_floor(simulated)
    reports = []
    for ch in channels:
        i, j = ch.output_index, ch.input_index
        reports.append(
            ChannelReport(
                channel=ch,
                zeros_written=clean(channel_zeros(channel_system(written, ch)), floor=floor_w)
                if written is not None
                else [],
                zeros_simulated=clean(channel_zeros(channel_system(simulated, ch)), floor=floor_s),
                dc_gain_written=float(gains_w[i, j]) if gains_w is not None else float("nan"),
                dc_gain_simulated=float(gains_s[i, j]),
            )
        )
    discrete = control.isdtime(simulated, strict=True)
    return LTIReport(
        name=name,
        dt=dt,
        method=method,
        written=written,
        simulated=simulated,
        written_modes=modes(clean(written.poles(), floor=floor_w)) if written is not None else [],
        simulated_modes=modes(clean(simulated.poles()), dt=dt if discrete else None),
        channels=reports,
        poles_by_input={
            name: clean(input_poles(reference, [j]), floor=_noise_floor(reference))
            for j, name in enumerate(inputs)
        },
        heading=heading,
    )


def _snap(gains: np.ndarray) -> np.ndarray:
    """Gains below 1e-12 of the largest finite one are round-off: exactly zero."""
    finite = np.abs(gains[np.isfinite(gains)])
    scale = float(finite.max()) if finite.size else 0.0
    out = gains.copy()
    out[np.isfinite(out) & (np.abs(out) <= 1e-12 * scale)] = 0.0
    return out


def _noise_floor(system: control.StateSpace) -> float:
    """Below this, a computed pole or zero coordinate is round-off (a multiple root
    splits by about sqrt(eps) times the scale of A)."""
    A = np.asarray(system.A, dtype=float)
    return 1e-7 * max(1.0, float(np.linalg.norm(A))) if A.size else 0.0


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None
