"""Figures of one LTI block: Bode plot, pole-zero map and step responses, as written and as
simulated.

The Bode plot shows the system as written and as simulated on one figure up to
the Nyquist frequency π/T; the pole-zero map the s plane and the z plane (with
a zoom, since at fast sampling every pole sits near z = 1); the step responses
one panel per distinct channel. Channels that are identical (the axes of a
diagonal filter) are drawn once.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from blocks.analysis.channels import channel_system
from blocks.analysis.figures import save_figure, square_up, unit_circle, xy, zoom_on
from blocks.analysis.frequency_response import (
    frequency_response,
    magnitude_db,
    phase_deg,
    response,
)
from blocks.analysis.lti_report import ChannelReport, LTIReport
from blocks.analysis.step_response import step_response

#: At most this many channels are drawn in one figure (legends stay readable).
MAX_CHANNELS = 6


def bode_figure(report: LTIReport) -> Figure:
    """Magnitude and phase of each channel: as written (solid) and as simulated (dashed)."""
    nyquist = report.nyquist_frequency
    distinct = distinct_channels(report)[:MAX_CHANNELS]
    bode = frequency_response(report, [channel for channel, _ in distinct])
    omega = bode.omega
    fig = Figure(figsize=(8, 7.5), layout="constrained")
    mag_ax, phase_ax = fig.subplots(2, 1, sharex=True)
    for n, ((_channel, label), curve) in enumerate(zip(distinct, bode.channels, strict=True)):
        color = f"C{n}"
        if curve.written is not None:
            h = curve.written
            mag_ax.semilogx(omega, magnitude_db(h), color=color, label=f"{label} written")
            phase_ax.semilogx(omega, phase_deg(h), color=color)
        hd = curve.simulated
        mag_ax.semilogx(omega, magnitude_db(hd), "--", color=color, label=f"{label} simulated")
        phase_ax.semilogx(omega, phase_deg(hd), "--", color=color)
    for ax in (mag_ax, phase_ax):
        if np.isfinite(nyquist):
            ax.axvline(nyquist, color="0.4", lw=0.8, ls=":")
        ax.grid(True, which="both", alpha=0.3)
    mag_ax.set_ylabel("magnitude (dB)")
    phase_ax.set_ylabel("phase (deg)")
    phase_ax.set_xlabel("frequency (rad/s); dotted line: Nyquist π/T")
    fig.legend(*mag_ax.get_legend_handles_labels(), loc="outside lower center", fontsize=7, ncol=2)
    sampled = (
        "continuous: simulated as written (dashed)"
        if report.continuous
        else f"sampled at T = {report.dt:g} s ({report.method}, dashed)"
    )
    written = "as written (solid), " if report.written is not None else ""
    mag_ax.set_title(f"Bode plot of {report.name!r}: {written}{sampled}", fontsize=10)
    _note_omitted(fig, report)
    return fig


def pole_zero_figure(report: LTIReport) -> Figure:
    """Poles (x) and zeros (o) in the s plane (written, and simulated as ln(z)/T) and z plane."""
    fig = Figure(figsize=(14, 4.8), layout="constrained")
    s_ax, z_ax, zoom_ax = fig.subplots(1, 3)
    if report.written is not None:
        s_ax.plot(*xy([m.s for m in report.written_modes]), "x", ms=10, mew=2, label="poles")
        zeros = [z for c in report.channels for z in c.zeros_written]
        s_ax.plot(*xy(zeros), "o", mfc="none", ms=9, label="zeros (all channels)")
    finite = [m.s for m in report.simulated_modes if np.isfinite(m.s.real)]
    s_ax.plot(*xy(finite), "+", ms=12, mew=1.5, label="simulated poles, ln(z)/T")
    s_ax.axhline(0, color="0.5", lw=0.6)
    s_ax.axvline(0, color="0.5", lw=0.6)
    square_up(s_ax, [m.s for m in report.written_modes] + finite)
    s_ax.set_xlabel("Re s (1/s)")
    s_ax.set_ylabel("Im s (rad/s)")
    s_ax.set_title("s plane (as written)", fontsize=10)
    s_ax.legend(fontsize=8)
    s_ax.grid(True, alpha=0.3)
    if report.continuous:  # nothing sampled: no z plane
        for ax in (z_ax, zoom_ax):
            ax.set_visible(False)
        fig.suptitle(f"Pole-zero map of {report.name!r} (continuous)", fontsize=11)
        return fig
    zeros = [z for c in report.channels for z in c.zeros_simulated]
    poles = [m.pole for m in report.simulated_modes]
    for ax in (z_ax, zoom_ax):
        unit_circle(ax)
        ax.plot(*xy(poles), "x", ms=10, mew=2, label="poles")
        ax.plot(*xy(zeros), "o", mfc="none", ms=9, label="zeros (all channels)")
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
    z_ax.set_title(f"z plane (as simulated, T = {report.dt:g} s)", fontsize=10)
    z_ax.legend(fontsize=8)
    near = [z for z in zeros if poles and min(abs(z - p) for p in poles) < 0.05]
    zoom_on(zoom_ax, poles + near)
    zoom_ax.set_title("z plane, close to the poles", fontsize=10)
    fig.suptitle(f"Pole-zero map of {report.name!r}", fontsize=11)
    return fig


def step_figure(report: LTIReport) -> Figure:
    """Unit step response of each distinct channel, one panel each (their scales differ):
    as written (line) and as simulated (dashed, samples held)."""
    channels = distinct_channels(report)[:MAX_CHANNELS]
    steps = step_response(report, [channel for channel, _ in channels])
    fig = Figure(figsize=(8, 1.2 + 1.9 * len(channels)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(channels), 1, sharex=True, squeeze=False)[:, 0])
    for k, ((_channel, label), curve, ax) in enumerate(
        zip(channels, steps.channels, axes, strict=True)
    ):
        if curve.written is not None:
            ax.plot(steps.t_written, curve.written, color=f"C{k}", label="as written")
        ax.step(
            steps.t_simulated,
            curve.simulated,
            "--",
            where="post",
            color="k",
            lw=0.9,
            label="as simulated",
        )
        ax.set_title(label, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Unit step responses of {report.name!r}", fontsize=10)
    _note_omitted(fig, report)
    return fig


def write_lti_figures(
    report: LTIReport, directory: str | os.PathLike, prefix: str = ""
) -> list[Path]:
    """The Bode, pole-zero and step PNGs of ``report`` in ``directory``; returns their paths."""
    base = Path(directory)
    stem = f"{prefix}{report.name}"
    return [
        save_figure(bode_figure(report), base / f"{stem}-bode.png"),
        save_figure(pole_zero_figure(report), base / f"{stem}-pzmap.png"),
        save_figure(step_figure(report), base / f"{stem}-step.png"),
    ]


def distinct_channels(report: LTIReport) -> list[tuple[ChannelReport, str]]:
    """The channels with distinct transfers, each with a label naming its twins.

    The two axes of a diagonal filter have the same transfer; drawing both
    would only hide one curve under the other.
    """
    probe = np.array([0.3, 3.0, 30.0, 300.0]) * min(1.0, report.top_frequency / 3000)
    groups: list[tuple[ChannelReport, np.ndarray, list[str]]] = []
    for ch in report.channels:
        sig = np.concatenate(
            [
                response(channel_system(sys, ch.channel), probe)
                for sys in (report.written, report.simulated)
                if sys is not None
            ]
        )
        for _first, ref, labels in groups:
            if np.allclose(sig, ref, rtol=1e-9, atol=1e-14 * (np.max(np.abs(ref)) + 1e-300)):
                labels.append(ch.channel.label)
                break
        else:
            groups.append((ch, sig, [ch.channel.label]))
    out = []
    for first, _, labels in groups:
        label = labels[0] if len(labels) == 1 else f"{labels[0]} (= {', '.join(labels[1:])})"
        out.append((first, label))
    return out


# -- helpers --------------------------------------------------------------------------------


def _note_omitted(fig: Figure, report: LTIReport) -> None:
    if len(report.channels) > MAX_CHANNELS:
        fig.text(
            0.01,
            0.005,
            f"{len(report.channels) - MAX_CHANNELS} further channels not drawn",
            fontsize=7,
        )
