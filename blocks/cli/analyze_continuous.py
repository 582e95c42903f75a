"""``blocks analyze --closed-loop`` on a diagram whose states are all continuous.

The continuous loop dy/dt = A y around the run state at ``--at``: its poles s
(exact Jacobian of the traced right-hand side, or finite differences where
the trace does not allow it, the report saying why), and with ``--loop-at`` /
``--transfer`` the continuous loop transfer L(jω) and signal transfers. The
document has the same shape as the sampled loop's, with ``kind: continuous``
and the method in it. :mod:`blocks.cli.analyze` calls this.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from blocks.analysis.continuous_io import (
    IOSystem,
    continuous_component_loops,
    continuous_signal_transfer,
)
from blocks.analysis.continuous_linearization import linearize_continuous
from blocks.analysis.continuous_loop import METHODS
from blocks.engine.simulator import RunState, Simulator


def continuous_closed_loop(
    sim: Simulator, start: RunState, args: argparse.Namespace, out: Path | None
) -> tuple[dict[str, Any], str, list[Path]]:
    """(JSON document, text, written figures) of the continuous loop at ``start``."""
    lin = linearize_continuous(sim, state=start)
    document: dict[str, Any] = {"diagram": sim.diagram.name, "closed_loop": lin.to_json()}
    text = lin.table()
    figures: list[Path] = []
    if out is not None:
        from blocks.analysis.continuous_plots import continuous_poles_figure
        from blocks.analysis.figures import save_figure

        name = f"analysis-{sim.diagram.name}-loop-t{lin.time:g}.png"
        figures.append(save_figure(continuous_poles_figure(lin), out / name))
    if args.loop_at:
        from blocks.analysis.loop_report import loop_report

        found = continuous_component_loops(sim, start, args.loop_at)
        note = method_note(found.values())
        loops = {name: io.system for name, io in found.items()}
        summary, loop_text, loop_figures = loop_report(
            sim, start, args.loop_at, out, loops=loops, note=note
        )
        document["loop_transfer"] = summary
        document["loop_transfer_method"] = note
        text += "\n\n" + loop_text
        figures += loop_figures
    if args.transfer:
        from blocks.analysis.transfer_report import transfer_report

        io = continuous_signal_transfer(sim, start, *args.transfer)
        note = method_note([io])
        summary, transfer_text, transfer_figures = transfer_report(
            sim, start, *args.transfer, out, system=io.system, note=note
        )
        document["transfer"] = summary
        document["transfer_method"] = note
        text += "\n\n" + transfer_text
        figures += transfer_figures
    return document, text, figures


def method_note(found: Iterable[IOSystem]) -> str:
    """How continuous transfers were found, in words (the first fallback's reason, if any)."""
    fallback = [io for io in found if io.method != "exact"]
    if not fallback:
        return f"continuous loop, s = jω: {METHODS['exact']} with the analysis point"
    return (
        f"continuous loop, s = jω: {METHODS['finite differences']} with the analysis point "
        f"({fallback[0].note})"
    )
