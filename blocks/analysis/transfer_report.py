"""The frequency response between two named signals of the linearized loop, as text and a figure.

For each pair (component of the target, component of the source) of
:func:`~blocks.analysis.analysis_point.signal_transfer`: the DC gain (z = 1),
the peak gain and where it is, and a Bode figure of every pair up to the
Nyquist frequency. A continuous transfer (dt = 0, from
:mod:`blocks.analysis.continuous_io`) is read on s = jω, its DC gain at s = 0,
up to where it has rolled off.
"""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
from matplotlib.figure import Figure

from blocks.analysis.analysis_point import signal_transfer
from blocks.analysis.figures import save_figure
from blocks.analysis.loop_report import top_frequency
from blocks.engine.simulator import RunState, Simulator


def pair_responses(system: control.StateSpace, omega: np.ndarray) -> dict[str, np.ndarray]:
    """T(e^{jωT}) (continuous: T(jω)) of every (output, input) pair, keyed ``input -> output``."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    eye = np.eye(A.shape[0])
    z = np.exp(1j * omega * system.dt) if system.dt else 1j * omega
    full = np.array([C @ np.linalg.solve(zk * eye - A, B) + D for zk in z])  # (n_w, out, in)
    return {
        f"{system.input_labels[j]} -> {system.output_labels[i]}": full[:, i, j]
        for i in range(full.shape[1])
        for j in range(full.shape[2])
    }


def transfer_report(
    sim: Simulator,
    start: RunState,
    source: str,
    target: str,
    out: Path | None,
    system: control.StateSpace | None = None,
    note: str | None = None,
):
    """(JSON summary, text, written figures) for the transfer from ``source`` to ``target``.

    ``system`` is the transfer when it is known already (a continuous loop's);
    by default that of the sampled loop. ``note`` says how it was found.
    """
    if system is None:
        system = signal_transfer(sim, source, target, state=start)
    time = start.k * sim.base_step
    top = math.pi / system.dt if system.dt else _top(system)  # Nyquist, or the roll-off
    omega = np.logspace(-2, math.log10(top), 2000)
    responses = pair_responses(system, omega)
    dc = pair_responses(system, np.array([0.0]))
    lines = [f"Transfer from {source} (added disturbance) to {target}, t = {time:g} s"]
    if note:
        lines.append(f"  ({note})")
    summary = {}
    for name, h in responses.items():
        k = int(np.argmax(np.abs(h)))
        gain0 = complex(dc[name][0])
        summary[name] = {
            "dc_gain": gain0.real if math.isfinite(abs(gain0)) else None,
            "peak_gain": float(abs(h[k])),
            "peak_frequency": float(omega[k]),
        }
        lines.append(
            f"  {name:<40} DC gain {gain0.real:10.4g}   peak {abs(h[k]):10.4g} "
            f"({20 * math.log10(abs(h[k]) + 1e-300):6.1f} dB) at {omega[k]:.4g} rad/s"
        )
    figures = []
    if out is not None:
        title = f"{source} -> {target}, t = {time:g} s"
        fig = _bode(responses, omega, top if system.dt else None, title)
        safe = f"{source}-to-{target}".replace(".", "-").replace("[", "").replace("]", "")
        figures.append(save_figure(fig, out / f"analysis-{sim.diagram.name}-{safe}-t{time:g}.png"))
    return summary, "\n".join(lines), figures


def _top(system: control.StateSpace) -> float:
    """The top of a continuous transfer's grid: the highest of its SISO pairs' (rad/s)."""
    return max(
        top_frequency(system[i, j]) for i in range(system.noutputs) for j in range(system.ninputs)
    )


def _bode(responses: dict[str, np.ndarray], omega, nyquist: float | None, title: str) -> Figure:
    fig = Figure(figsize=(8, 7), layout="constrained")
    mag_ax, phase_ax = fig.subplots(2, 1, sharex=True)
    for n, (name, h) in enumerate(responses.items()):
        with np.errstate(divide="ignore"):
            mag_ax.semilogx(omega, 20 * np.log10(np.abs(h)), color=f"C{n % 10}", label=name)
        phase_ax.semilogx(omega, np.degrees(np.unwrap(np.angle(h))), color=f"C{n % 10}")
    for ax in (mag_ax, phase_ax):
        if nyquist is not None:
            ax.axvline(nyquist, color="0.4", lw=0.8, ls=":")
        ax.grid(True, which="both", alpha=0.3)
    mag_ax.set_ylabel("magnitude (dB)")
    phase_ax.set_ylabel("phase (deg)")
    phase_ax.set_xlabel(
        "frequency (rad/s); dotted line: Nyquist π/T"
        if nyquist is not None
        else "frequency (rad/s)"
    )
    fig.legend(*mag_ax.get_legend_handles_labels(), loc="outside lower center", fontsize=7, ncol=2)
    mag_ax.set_title(f"Frequency response of the linearized loop: {title}", fontsize=10)
    return fig
