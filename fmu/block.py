"""The block type ``fmu``: an FMU (FMI 2.0 or 3.0, co-simulation or model exchange) as a block.

The FMU's state lives in its binary, outside the engine's run state, so the
block's engine state is only the number of communication steps taken,
``(n,)``: ``update`` does one ``doStep`` (or, for model exchange, integrates
one step) and returns ``(n + 1,)``. The block therefore follows one run
forwards. A run that starts again at ``n = 0`` re-instantiates the FMU; asking
for any other state than the one the FMU is at (re-running from an old state,
single-tick linearization from a saved state) is refused with a clear error.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from blocks.engine.backend import Backend
from blocks.engine.block import Block
from blocks.errors import DiagramError, ParameterError
from blocks.library.registry import register
from fmu.archive import check_archive, extract_safely
from fmu.description import (
    feedthrough,
    load_description,
    map_ports,
    resolve_start_values,
)
from fmu.errors import FMUFileError
from fmu.kernels import fast_kernels
from fmu.run import FMURun

INTERFACES = ("auto", "CoSimulation", "ModelExchange")


@register("fmu")
class FMUBlock(Block):
    """An FMU as a block: its inputs and outputs as ports, one communication step per hit.

    Parameters
    ----------
    path : str
        The FMU file (``.fmu``), FMI 2.0 or 3.0.
    dt
        Communication step, s: the block's sample period. Each hit sets the
        inputs, reads the outputs, then advances the FMU by ``dt``.
    inputs
        The FMU variables driven by the block's input ports: a list of variable
        names (or array base names ``x`` for ``x[1]``, ``x[2]``, ...), one port
        each named after it, or a mapping ``port: [variable, ...]``. Default:
        every variable of causality input.
    outputs
        The FMU variables read into the output ports, as for ``inputs``
        (causality output, local or calculatedParameter). Default: every output.
    start_values
        Values set before initialization, ``variable name: value`` (parameters,
        or inputs; an array base name takes a list).
    interface : str
        ``CoSimulation``, ``ModelExchange``, or ``auto`` (co-simulation when the
        FMU offers it).
    substeps
        Model exchange only: RK4 steps per communication step (the block
        integrates with a fixed step dt/substeps).
    """

    #: Its state lives inside the FMU's binary, not in the engine's run state: a
    #: linearization (which re-runs perturbed copies of the run state) cannot use it.
    linearizable = False

    def __init__(
        self,
        path: str,
        dt: float,
        inputs: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
        outputs: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
        start_values: Mapping[str, Any] | None = None,
        interface: str = "auto",
        substeps: int = 1,
    ) -> None:
        self.path = path
        self.dt = dt
        self.inputs = inputs
        self.outputs = outputs
        self.start_values = dict(start_values or {})
        self.interface = interface
        self.substeps = substeps
        label = Path(path).name
        if interface not in INTERFACES:
            raise ParameterError(f"fmu: interface must be one of {', '.join(INTERFACES)}")
        if not isinstance(substeps, int) or isinstance(substeps, bool) or substeps < 1:
            raise ParameterError(f"fmu: substeps must be a positive integer, got {substeps!r}")
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not dt > 0:
            raise ParameterError(f"fmu: dt (the communication step, s) must be positive: {dt!r}")
        check_archive(path)  # before anything reads the zip
        md = load_description(str(path), label)
        kind = _interface(md, interface, label)
        in_ports = map_ports(md, inputs, ("input",), label, "input")
        out_ports = map_ports(
            md, outputs, ("output", "local", "calculatedParameter", "parameter"), label, "output"
        )
        starts = resolve_start_values(md, self.start_values, label)
        super().__init__(
            inputs=[m.port for m in in_ports],
            outputs=[m.port for m in out_ports],
            feedthrough=feedthrough(md, in_ports, out_ports),
            sample_time=dt,
        )
        #: The FMU's model description (fmpy.model_description.ModelDescription).
        self.model_description = md
        #: The FMI interface run: ``CoSimulation`` or ``ModelExchange``.
        self.kind = kind
        self._run = FMURun(label, md, kind, extract_safely(path), in_ports, out_ports)
        self._run.starts = starts
        self._run.substeps = substeps
        self._finalizer = weakref.finalize(self, self._run.close)

    def close(self) -> None:
        """Free the FMU instance and remove its unpacked folder (also done when collected)."""
        self._finalizer()

    def initial_state(self) -> tuple:
        return (0,)

    def output(self, t, state, inputs):
        run = self._run
        run.follow(t, state[0], inputs)
        run.set_inputs(inputs)
        values = run.read_outputs()
        return tuple(tuple(values[a:b]) for a, b in run.out_bounds)

    def update(self, t, state, inputs):
        run = self._run
        run.follow(t, state[0], inputs)
        run.set_inputs(inputs)
        run.step(t, self.dt)
        return (run.n,)

    def kernels(self, backend: Backend):
        if backend.members is not None:
            raise DiagramError(
                f"FMU {self._run.label}: an fmu block runs a single member; it cannot run "
                f"{backend.members} members at once"
            )
        return fast_kernels(self, self._run)


def _interface(md, interface: str, label: str) -> str:
    offered = [
        name
        for name, impl in (("CoSimulation", md.coSimulation), ("ModelExchange", md.modelExchange))
        if impl is not None
    ]
    if interface == "auto":
        if not offered:
            raise FMUFileError(label, "offers neither co-simulation nor model exchange")
        return offered[0]
    if interface not in offered:
        raise FMUFileError(
            label, f"has no {interface} interface; it offers {', '.join(offered) or 'none'}"
        )
    return interface
