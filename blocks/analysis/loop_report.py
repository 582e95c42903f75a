"""Loop-at-a-time stability margins and Bode plots of the loop broken at a signal.

For a signal of width n, each component is broken in turn with the others
closed (loop-at-a-time, the usual reading of margins of a MIMO loop); each
SISO loop transfer L gets every crossover of |L| = 1 (with its phase margin)
and of arg L = −180° (with its gain margin) on a fine grid up to the Nyquist
frequency, and the count of its open-loop poles outside the unit circle. All
crossovers, not the single smallest margin that ``control.stability_margins``
returns: a loop around a robot arm crosses several times, and an open loop
with unstable poles makes the smallest margin meaningless on its own. One Bode
figure shows all the component loops.

A continuous loop (python-control dt = 0, from
:mod:`blocks.analysis.continuous_io`) is read the same way on s = jω: its grid
runs up to where the loop has rolled off instead of up to Nyquist, and its
unstable open-loop poles are those with Re s > 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
from matplotlib.figure import Figure

from blocks.analysis.analysis_point import loop_transfer, resolve_signal
from blocks.analysis.figures import save_figure
from blocks.engine.simulator import RunState, Simulator


def component_loops(sim: Simulator, start: RunState, signal: str) -> dict[str, control.StateSpace]:
    """The SISO loop transfer of each component of ``signal``, by ``block.port[i]``."""
    point = resolve_signal(sim, signal)
    return {
        f"{point.block}.{point.port}[{i}]": loop_transfer(
            sim, f"{point.block}.{point.port}[{i}]", state=start
        )
        for i in point.components
    }


@dataclass
class Crossings:
    """Where a SISO loop transfer crosses |L| = 1 and arg L = −180°, on a fine grid.

    ``gain_crossovers`` lists (ω rad/s, phase margin deg) and ``phase_crossovers``
    (ω rad/s, gain margin dB); ``unstable_open_loop`` counts the open-loop poles
    with |z| > 1 and ``marginal_open_loop`` those on the unit circle (within
    1e-9): the Nyquist criterion needs them; with any, a margin alone does not
    say whether the closed loop is stable. For a ``continuous`` loop they are the
    poles with Re s > 0 and those on the imaginary axis (|Re s| ≤ 1e-9).
    """

    gain_crossovers: list[tuple[float, float]]
    phase_crossovers: list[tuple[float, float]]
    unstable_open_loop: int
    marginal_open_loop: int = 0
    continuous: bool = False

    def to_json(self) -> dict:
        """The crossovers and open-loop pole counts as plain data."""
        # Marginal poles: on the imaginary axis (continuous), on the unit circle (discrete).
        marginal = "imaginary_axis" if self.continuous else "unit_circle"
        return {
            "gain_crossovers": [
                {"frequency": w, "phase_margin_deg": pm} for w, pm in self.gain_crossovers
            ],
            "phase_crossovers": [
                {"frequency": w, "gain_margin_db": gm} for w, gm in self.phase_crossovers
            ],
            "unstable_open_loop_poles": self.unstable_open_loop,
            f"open_loop_poles_on_{marginal}": self.marginal_open_loop,
        }


def crossings(loop: control.StateSpace, points: int = 20000) -> Crossings:
    """All crossovers of ``loop`` between 1e-3 rad/s and :func:`top_frequency`."""
    omega = np.logspace(-3, math.log10(top_frequency(loop)), points)
    h = frequency_response(loop, omega)
    mag = np.abs(h)
    gain, phase = [], []
    for i in np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0):
        w, hk = _interpolate(omega, h, i, np.log(mag[i]), np.log(mag[i + 1]))
        pm = (math.degrees(np.angle(hk)) + 180.0) % 360.0
        gain.append((w, pm - 360.0 if pm > 180.0 else pm))
    for i in np.flatnonzero(np.diff(np.sign(h.imag)) != 0):
        w, hk = _interpolate(omega, h, i, h.imag[i], h.imag[i + 1])
        if hk.real < 0:
            phase.append((w, -20.0 * math.log10(abs(hk))))
    poles = np.linalg.eigvals(np.asarray(loop.A, dtype=float)) if loop.nstates else np.zeros(0)
    if not loop.dt:
        outside = int(np.sum(poles.real > 1e-9))
        on_axis = int(np.sum(np.abs(poles.real) <= 1e-9))
        return Crossings(gain, phase, outside, on_axis, continuous=True)
    radius = np.abs(poles)
    outside = int(np.sum(radius > 1.0 + 1e-9))
    on_circle = int(np.sum(np.abs(radius - 1.0) <= 1e-9))
    return Crossings(gain, phase, outside, on_circle)


def frequency_response(loop: control.StateSpace, omega: np.ndarray) -> np.ndarray:
    """L(e^{jωT}) of a SISO discrete loop (L(jω) of a continuous one) at ``omega`` (rad/s)."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (loop.A, loop.B, loop.C, loop.D))
    eye = np.eye(A.shape[0])
    z = np.exp(1j * omega * loop.dt) if loop.dt else 1j * omega
    return np.array([(C @ np.linalg.solve(zk * eye - A, B) + D)[0, 0] for zk in z])


def top_frequency(loop: control.StateSpace) -> float:
    """The top of a loop's frequency grid, rad/s.

    The Nyquist frequency π/T of a discrete loop; for a continuous one, 100 times
    its fastest pole (at least 100 rad/s), raised by decades (up to 1e9 rad/s)
    until the strictly proper part of L has fallen below 1e-3.
    """
    if loop.dt:
        return math.pi / loop.dt
    A = np.asarray(loop.A, dtype=float)
    fastest = float(np.max(np.abs(np.linalg.eigvals(A)), initial=0.0)) if A.size else 0.0
    top = 100.0 * max(1.0, fastest)
    D = np.asarray(loop.D, dtype=float)[0, 0]
    while top < 1e9 and abs(frequency_response(loop, np.array([top]))[0] - D) > 1e-3:
        top *= 10.0
    return top


def _interpolate(omega, h, i, f0, f1) -> tuple[float, complex]:
    """The zero of f between grid points i and i+1 (linear in log ω), and h there."""
    frac = f0 / (f0 - f1) if f0 != f1 else 0.5
    lw = math.log(omega[i]) + frac * (math.log(omega[i + 1]) - math.log(omega[i]))
    return math.exp(lw), complex(h[i] + frac * (h[i + 1] - h[i]))


def loop_bode_figure(loops: dict[str, control.StateSpace], time: float) -> Figure:
    """|L| and arg L of each component loop, up to the Nyquist frequency (or the roll-off)."""
    dt = next(iter(loops.values())).dt
    nyquist = math.pi / dt if dt else max(top_frequency(loop) for loop in loops.values())
    omega = np.logspace(-2, math.log10(nyquist), 800)
    fig = Figure(figsize=(8, 6.5), layout="constrained")
    mag_ax, phase_ax = fig.subplots(2, 1, sharex=True)
    for n, (name, loop) in enumerate(loops.items()):
        h = frequency_response(loop, omega)
        mag_ax.semilogx(omega, 20 * np.log10(np.abs(h)), color=f"C{n}", label=f"L at {name}")
        phase = np.degrees(np.unwrap(np.angle(h)))
        phase -= 360.0 * math.ceil(phase[-1] / 360.0)  # the Nyquist end in (-360, 0]
        phase_ax.semilogx(omega, phase, color=f"C{n}")
    mag_ax.axhline(0, color="0.4", lw=0.8)
    for ax in (mag_ax, phase_ax):
        if dt:
            ax.axvline(nyquist, color="0.4", lw=0.8, ls=":")
        ax.grid(True, which="both", alpha=0.3)
    phase_ax.axhline(-180, color="0.4", lw=0.8)
    mag_ax.set_ylabel("|L| (dB)")
    phase_ax.set_ylabel("arg L (deg)")
    phase_ax.set_xlabel(
        "frequency (rad/s); dotted line: Nyquist π/T" if dt else "frequency (rad/s), L(jω)"
    )
    mag_ax.legend(fontsize=8)
    mag_ax.set_title(
        f"Loop transfer, loop broken one component at a time, t = {time:g} s", fontsize=10
    )
    return fig


def loop_report(
    sim: Simulator,
    start: RunState,
    signal: str,
    out: Path | None,
    loops: dict[str, control.StateSpace] | None = None,
    note: str | None = None,
):
    """(JSON summary, text table, written figures) for the loop broken at ``signal``.

    ``loops`` are the component loops when they are known already (a continuous
    loop's, from :mod:`blocks.analysis.continuous_io`); by default those of the
    sampled loop. ``note`` is a line saying how they were found.
    """
    loops = component_loops(sim, start, signal) if loops is None else loops
    time = start.k * sim.base_step
    lines = [
        f"Loop transfer L = -G, the loop broken at {signal} one component at a time "
        f"(the others closed), t = {time:g} s",
    ]
    if note:
        lines.append(f"  ({note})")
    continuous = not next(iter(loops.values())).dt
    unstable, marginal, outside = (
        ("with Re s > 0", "on the imaginary axis", "in the right half plane")
        if continuous
        else ("with |z| > 1", "on the unit circle", "outside the unit circle")
    )
    summary = {}
    for name, loop in loops.items():
        found = crossings(loop)
        summary[name] = found.to_json()
        gains = (
            ", ".join(
                f"{w:.4g} rad/s (phase margin {pm:.3g} deg)" for w, pm in found.gain_crossovers
            )
            or "none"
        )
        phases = (
            ", ".join(
                f"{w:.4g} rad/s (gain margin {gm:.3g} dB)" for w, gm in found.phase_crossovers
            )
            or "none"
        )
        lines += [
            f"  {name}: open-loop poles: {found.unstable_open_loop} {unstable}, "
            f"{found.marginal_open_loop} {marginal}",
            f"    |L| = 1 at   {gains}",
            f"    arg L = -180 deg at {phases}",
        ]
    if any(found_json["unstable_open_loop_poles"] for found_json in summary.values()):
        lines.append(
            f"  with open-loop poles {outside}, stability follows from the "
            "encirclements of -1 (Nyquist), not from a margin alone"
        )
    text = "\n".join(lines)
    figures = []
    if out is not None:
        safe = signal.replace(".", "-").replace("[", "").replace("]", "")
        figures.append(
            save_figure(
                loop_bode_figure(loops, time),
                out / f"analysis-{sim.diagram.name}-loop-{safe}-t{time:g}.png",
            )
        )
    return summary, text, figures
