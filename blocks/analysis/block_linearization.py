"""Linearization of any block, or group of blocks, around an operating point.

For a selection (:mod:`blocks.analysis.selection`: one block, or a list of
flat block names) at an operating point (:mod:`blocks.analysis.operating_point`:
the run at a time, given states and inputs, or a trim), the linear system from
its inputs to its outputs:

* discrete, at the selection's sample time T:
  x[j+1] = A x[j] + B u[j], y[j] = C x[j] + D u[j], with A = ∂update/∂x, ...;
* continuous: dx/dt = A x + B u, y = C x + D u, with A = ∂derivatives/∂x, ...;
* static (no state): y = D u,

all deviations from the operating point, as a python-control ``StateSpace``
(``.transfer_function()`` gives the ``TransferFunction``). A, B, C, D are the
exact derivatives of the blocks' traced program
(:mod:`blocks.analysis.selection_trace`, the engine's forward mode), not finite
differences. A discrete PID is linear where its output is within its limits:
its linearization is then its transfer function exactly.

The report adds what :func:`~blocks.analysis.lti_report.system_report` gives an
LTI block (modes, channels, DC gains, zeros, the Bode and step figures) and, for
a selection with one input and one output, its crossovers read as a loop
transfer L (negative feedback, as ``control.stability_margins``): the margins
when the selection is an open loop.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control
import numpy as np

from blocks.analysis.channels import channel_system
from blocks.analysis.errors import LinearizationError
from blocks.analysis.loop_report import Crossings, crossings
from blocks.analysis.lti_report import LTIReport, system_report
from blocks.analysis.operating_point import OperatingPoint, operating_point_at
from blocks.analysis.selection import Selection, select
from blocks.analysis.selection_trace import SelectionProgram, evaluate_at, trace_selection
from blocks.analysis.trim import TOLERANCE, Target, TrimResult, trim
from blocks.engine.diagram import Diagram
from blocks.engine.simulator import Simulator

#: How each kind of selection is written.
EQUATIONS = {
    "discrete": "x[j+1] = A x[j] + B u[j], y[j] = C x[j] + D u[j]",
    "continuous": "dx/dt = A x + B u, y = C x + D u",
    "static": "y = D u (no state)",
}

Values = Mapping[str, float | Sequence[float]]

CROSSOVERS = "Crossovers, the system read as a loop transfer L (negative feedback):"


@dataclass
class BlockLinearization:
    """The linearized selection around ``point``, and the operating point's values.

    ``system`` is the python-control StateSpace (deviations from the point; its
    signal names are the components' with ``_`` for ``.``, which python-control
    refuses); ``f0`` is x⁺ (discrete) or dx/dt (continuous) at the point and
    ``y0`` the outputs there; ``trim`` the trim that found the point, if one did.
    """

    selection: Selection
    system: control.StateSpace
    point: OperatingPoint
    f0: np.ndarray
    y0: np.ndarray
    trim: TrimResult | None = None
    _report: LTIReport | None = field(default=None, repr=False)

    @property
    def A(self) -> np.ndarray:
        """∂(x⁺ or dx/dt)/∂x."""
        return np.asarray(self.system.A, dtype=float)

    @property
    def B(self) -> np.ndarray:
        """∂(x⁺ or dx/dt)/∂u."""
        return np.asarray(self.system.B, dtype=float)

    @property
    def C(self) -> np.ndarray:
        """∂y/∂x."""
        return np.asarray(self.system.C, dtype=float)

    @property
    def D(self) -> np.ndarray:
        """∂y/∂u."""
        return np.asarray(self.system.D, dtype=float)

    def transfer_function(self) -> control.TransferFunction:
        """The linearization as a python-control TransferFunction (MIMO: one per channel)."""
        return control.tf(self.system)

    def poles(self) -> np.ndarray:
        """The poles: z (discrete) or s (continuous); none for a static selection."""
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, dtype=complex)

    def report(self) -> LTIReport:
        """Modes, channels, DC gains and zeros (the LTI block report of this system)."""
        if self._report is None:
            continuous = self.selection.kind != "discrete"
            self._report = system_report(
                self.selection.label.replace(",", "+"),
                self.system,
                self.system if continuous else None,
                dt=self.selection.dt,
                method="linearized",
                inputs=self.selection.input_names,
                outputs=self.selection.output_names,
                heading=self.heading(),
            )
        return self._report

    def margins(self) -> dict[str, Crossings]:
        """The crossovers of a SISO selection read as a loop transfer L (negative feedback).

        Empty for a static or MIMO selection: a channel of a MIMO system is no loop
        transfer alone (break the loop at a signal with ``--closed-loop --loop-at``).
        """
        if not self.A.size or self.B.shape[1] != 1 or self.C.shape[0] != 1:
            return {}
        return {
            c.channel.label: crossings(channel_system(self.system, c.channel))
            for c in self.report().channels
        }

    def heading(self) -> str:
        """The first line of the table: what was linearized, where, and how."""
        sel = self.selection
        what = f"block {sel.label!r}" if sel.single else f"blocks {sel.label}"
        kind = {
            "discrete": f"discrete, sampled every {sel.dt:g} s",
            "continuous": "continuous",
            "static": "static",
        }[sel.kind]
        return (
            f"Linearized {what} ({kind}) at t = {self.point.time:g} s (tick {self.point.tick}), "
            f"operating point: {self.point.source}"
        )

    def table(self) -> str:
        """The operating point, the report's tables and the margins, as text."""
        sel = self.selection
        lines = [
            self.heading(),
            f"  {EQUATIONS[sel.kind]}: the exact Jacobian of the traced "
            f"{'derivatives' if sel.kind == 'continuous' else 'update'} and output",
            "",
            "Operating point:",
        ]
        rate = {"discrete": "update - state", "continuous": "d/dt"}.get(sel.kind)
        x0 = self.point.states_of(sel)
        for i, name in enumerate(sel.state_names):
            extra = ""
            if rate is not None:
                drift = self.f0[i] - x0[i] if sel.kind == "discrete" else self.f0[i]
                extra = f"    {rate}: {drift:.6g}"
            lines.append(f"  state   {name:<28} {x0[i]:14.8g}{extra}")
        for name, value in zip(sel.input_names, self.point.inputs, strict=True):
            lines.append(f"  input   {name:<28} {value:14.8g}")
        for name, value in zip(sel.output_names, self.y0, strict=True):
            lines.append(f"  output  {name:<28} {value:14.8g}")
        if self.trim is not None:
            lines.append(
                f"  trimmed in {self.trim.evaluations} evaluations, largest residual "
                f"{self.trim.largest_residual:.3g}; free: {', '.join(self.trim.free) or 'none'}"
            )
        body = self.report().table().split("\n", 1)
        lines += ["", body[1].lstrip("\n") if len(body) > 1 else ""]
        margins = self.margins()
        if margins:
            lines += [
                "",
                "Crossovers of each channel read as a loop transfer L (negative feedback):",
            ]
            for label, found in margins.items():
                gains = ", ".join(
                    f"{w:.4g} rad/s (phase margin {pm:.3g} deg)" for w, pm in found.gain_crossovers
                )
                phases = ", ".join(
                    f"{w:.4g} rad/s (gain margin {gm:.3g} dB)" for w, gm in found.phase_crossovers
                )
                lines += [
                    f"  {label}: |L| = 1 at {gains or 'none'}",
                    f"  {'':{len(label)}}  arg L = -180 deg at {phases or 'none'}",
                ]
        return "\n".join(lines).rstrip()

    def to_json(self) -> dict:
        """The linearization as plain data: the point, A, B, C, D, the report and margins."""
        sel = self.selection
        return {
            "selection": list(sel.names),
            "label": sel.label,
            "kind": sel.kind,
            "dt": sel.dt,
            "time": self.point.time,
            "tick": self.point.tick,
            "operating_point": {
                "source": self.point.source,
                "states": dict(
                    zip(sel.state_names, self.point.states_of(sel).tolist(), strict=True)
                ),
                "inputs": dict(zip(sel.input_names, self.point.inputs.tolist(), strict=True)),
                "outputs": dict(zip(sel.output_names, self.y0.tolist(), strict=True)),
                "next_or_derivative": self.f0.tolist(),
            },
            "trim": None if self.trim is None else self.trim.to_json(),
            "states": list(sel.state_names),
            "inputs": sel.input_names,
            "outputs": sel.output_names,
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "report": self.report().to_json(),
            "margins": {label: found.to_json() for label, found in self.margins().items()},
        }


def linearize_blocks(
    diagram: Diagram | Simulator,
    names: str | Sequence[str],
    *,
    at: float = 0.0,
    states: Values | None = None,
    inputs: Values | None = None,
    base_step: float | None = None,
) -> BlockLinearization:
    """Linearize the block ``names`` (one name) or the group ``names`` (a list of flat names).

    The operating point is the run at ``at`` (s; t = 0, the initial state, by
    default), with the selection's ``states`` (``block.state[i]`` or
    ``block.state``) and ``inputs`` (``block.port[i]`` or ``block.port``, an input
    port driven from outside the selection) replaced where given.
    LinearizationError for a selection that cannot be linearized (naming the
    block and why); SimulationError when the run fails before ``at``.
    """
    sim, selection, traced = prepare(diagram, names, base_step)
    start = operating_point_at(sim, selection, at)
    fixed_x, fixed_u = resolve_values(selection, states, inputs)
    source = start.source if not (fixed_x or fixed_u) else f"{start.source}, with values given"
    point = start.replaced(selection, fixed_x, fixed_u, source=source)
    return linearize_at(traced, point)


def trim_blocks(
    diagram: Diagram | Simulator,
    names: str | Sequence[str],
    *,
    at: float = 0.0,
    states: Values | None = None,
    inputs: Values | None = None,
    outputs: Values | None = None,
    tolerance: float = TOLERANCE,
    base_step: float | None = None,
) -> BlockLinearization:
    """Trim the selection (:mod:`blocks.analysis.trim`) and linearize it at the trimmed point.

    ``states`` and ``inputs`` given are fixed, ``outputs`` (``block.port[i]`` or
    ``block.port`` of a block of the selection) are targets; the rest is free,
    started from the run at ``at``. TrimError when the trim does not converge.
    """
    sim, selection, traced = prepare(diagram, names, base_step)
    start = operating_point_at(sim, selection, at)
    fixed_x, fixed_u = resolve_values(selection, states, inputs)
    targets = resolve_targets(sim, selection, traced, outputs)
    found = trim(
        traced, start, states=fixed_x, inputs=fixed_u, targets=targets, tolerance=tolerance
    )
    lin = linearize_at(traced, found.point)
    lin.trim = found
    return lin


def prepare(
    diagram: Diagram | Simulator, names: str | Sequence[str], base_step: float | None = None
) -> tuple[Simulator, Selection, SelectionProgram]:
    """The simulator, the selection of ``names`` and its traced program."""
    sim = diagram if isinstance(diagram, Simulator) else Simulator(diagram, base_step=base_step)
    group = [names] if isinstance(names, str) else list(names)
    selection = select(sim, group)
    return sim, selection, trace_selection(sim, selection)


def linearize_at(traced: SelectionProgram, point: OperatingPoint) -> BlockLinearization:
    """The linearization of ``traced``'s selection at ``point``."""
    sel = traced.selection
    ev = evaluate_at(traced, point)
    n, m, p = len(sel.states), sel.input_count, len(sel.output_names)
    dt = sel.dt if sel.kind == "discrete" else 0
    system = control.ss(
        ev.A.reshape(n, n),
        ev.B.reshape(n, m),
        ev.C.reshape(p, n),
        ev.D.reshape(p, m),
        dt,
        states=[_signal(s) for s in sel.state_names],
        inputs=[_signal(s) for s in sel.input_names],
        outputs=[_signal(s) for s in sel.output_names],
        name=_signal(sel.label.replace(",", "+")),
    )
    return BlockLinearization(sel, system, point, ev.f, ev.y)


def resolve_values(
    selection: Selection, states: Values | None, inputs: Values | None
) -> tuple[dict[int, float], dict[int, float]]:
    """Named state and input values as positions (in ``selection.states``, input components)."""
    fixed_x = _assign(states or {}, selection.state_index)
    fixed_u = _assign(inputs or {}, selection.input_index)
    return fixed_x, fixed_u


def resolve_targets(
    sim: Simulator, selection: Selection, traced: SelectionProgram, outputs: Values | None
) -> list[Target]:
    """Named output targets as :class:`Target` s (each component of a whole port its own)."""
    targets = []
    for text, value in (outputs or {}).items():
        ref, comps = selection.output_index(text, sim)
        values = _spread(text, value, len(comps))
        for i, v in zip(comps, values, strict=True):
            index = ref.value_offset + i
            if index not in traced.computed:
                raise LinearizationError(f"{text!r}: {ref.label} is not computed by the selection")
            name = ref.component_names(selection.single)[i]
            targets.append(Target(name, index, v))
    return targets


def _assign(values: Values, resolve) -> dict[int, float]:
    out: dict[int, float] = {}
    for text, value in values.items():
        positions = resolve(text)
        for position, v in zip(positions, _spread(text, value, len(positions)), strict=True):
            out[position] = v
    return out


def _spread(text: str, value: float | Sequence[float], count: int) -> list[float]:
    """``value`` as ``count`` finite floats (a number for one component, or one per component)."""
    values = [value] if np.isscalar(value) else list(value)
    if len(values) != count:
        raise LinearizationError(
            f"{text!r} has {count} component(s): give {count} value(s), got {len(values)}"
        )
    out = [float(v) for v in values]
    if not all(np.isfinite(out)):
        raise LinearizationError(f"{text!r}: the values must be finite numbers, got {value!r}")
    return out


def _signal(name: str) -> str:
    """A name python-control accepts (it refuses dots)."""
    return name.replace(".", "_")
