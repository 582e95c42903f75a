"""The block type ``fmu``: an FMU (FMI 2.0 or 3.0, co-simulation or model exchange) as a block.

The FMU's state lives in its binary, outside the engine's run state, so the
block's engine state is only the number of communication steps taken,
``(n,)``: ``update`` does one ``doStep`` (or, for model exchange, integrates
one step) and returns ``(n + 1,)``. The block therefore follows one run
forwards. A run that starts again at ``n = 0`` re-instantiates the FMU; asking
for any other state than the one the FMU is at (re-running from an old state,
single-tick linearization from a saved state) is refused with a clear error.

Making the block reads only the archive (its directory and
``modelDescription.xml``): checking or drawing a diagram runs none of the
FMU's code. The binary is loaded when a run starts (or by :meth:`FMUBlock.prepare`),
by default in a child process (:mod:`fmu.isolation`), where a crash or a hang of the
FMU cannot take the run down.
"""

from __future__ import annotations

import math
import os
import weakref
from collections.abc import Mapping, Sequence
from typing import Any

from blocks.engine.block import Block
from blocks.errors import ParameterError
from blocks.library.registry import register
from fmu.model_exchange import DEFAULT_ATOL, DEFAULT_RTOL, DEFAULT_SOLVER, SOLVERS
from fmu.run import FMURun
from fmu.spec import INTERFACES, read_spec

#: Seconds an isolated FMU may take for one call (a step, or its start) by default.
DEFAULT_TIMEOUT = 60.0


@register("fmu")
class FMUBlock(Block):
    """An FMU as a block: its inputs and outputs as ports, one communication step per hit.

    Parameters
    ----------
    path
        The FMU file (``.fmu``), FMI 2.0 or 3.0; in a diagram file, a relative path is
        relative to the diagram file's folder.
    dt
        Communication step, s: the block's sample period. Each hit sets the
        inputs, reads the outputs, then advances the FMU by ``dt``.
    inputs
        The FMU variables driven by the block's input ports: a list of variable
        names (or array base names ``x`` for ``x[1]``, ``x[2]``, ...), one port
        each named after it, or a mapping ``port: [variable, ...]``. Default:
        every variable of causality input. Integer and Boolean variables take
        whole numbers and 0/1 from their (float) port components.
    outputs
        The FMU variables read into the output ports, as for ``inputs``
        (causality output, local, calculatedParameter or parameter). Default:
        every output. An FMI 3.0 array variable is a port of its element count.
    start_values
        Values set before initialization, ``variable name: value`` (parameters,
        or inputs; an array base name takes a list).
    interface : str
        ``CoSimulation``, ``ModelExchange``, or ``auto`` (co-simulation when the
        FMU offers it).
    substeps
        Model exchange only: with ``solver: rk4`` the fixed steps per
        communication step (step dt/substeps); with ``dopri5``/``dop853`` the
        largest step is dt/substeps (state events are seen where an event
        indicator has changed sign between two step ends, so more substeps
        catch an indicator that goes through zero and back within a step).
    solver : str
        Model exchange only: how the block integrates the FMU's continuous
        states over a communication step, with the engine's solver:
        ``dopri5`` (Dormand–Prince 5(4), error-controlled, the default),
        ``dop853`` (8(5,3), for tight tolerances) or ``rk4`` (classical
        Runge–Kutta, fixed step). State events are located within the step on
        the solver's dense output (to 1e-12 s); time events end a step exactly.
    rtol
        Model exchange with ``dopri5``/``dop853``: relative tolerance of the
        local error per state.
    atol
        Model exchange with ``dopri5``/``dop853``: absolute tolerance of the
        local error, in each state's unit.
    isolate : bool
        Run the FMU in a child process (the default): a crash (segfault, abort,
        exit) or a hang inside the FMU then stops the run with an error naming
        the block and the time, keeping the rows so far, and Ctrl-C or SIGTERM
        stop a hung FMU; the child's answers are checked data, never code.
        ``false`` runs it in this process, for speed (see docs/fmu.md): a crash
        there ends the Python process, and a hang can only be killed.
    timeout
        Isolated FMUs only: seconds one call into the FMU (a step, the start)
        may take before the child is killed and the run stops; default 60 s.
    """

    #: Its state lives inside the FMU's binary, not in the engine's run state: a
    #: linearization (which re-runs perturbed copies of the run state) cannot use it.
    linearizable = False
    #: Calling it twice for one tick would step the FMU twice: the engine must not.
    rewindable = False
    #: Its outputs come from the FMU's binary: the engine calls it as it is, never traces it.
    traceable = False

    def __init__(
        self,
        path: str | os.PathLike,
        dt: float,
        inputs: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
        outputs: Sequence[str] | Mapping[str, Sequence[str]] | None = None,
        start_values: Mapping[str, Any] | None = None,
        interface: str = "auto",
        substeps: int = 1,
        solver: str = DEFAULT_SOLVER,
        rtol: float = DEFAULT_RTOL,
        atol: float = DEFAULT_ATOL,
        isolate: bool = True,
        timeout: float | None = None,
    ) -> None:
        self.path = path
        self.dt = dt
        self.inputs = inputs
        self.outputs = outputs
        self.start_values = dict(start_values or {})
        self.interface = interface
        self.substeps = substeps
        self.solver = solver
        self.rtol = rtol
        self.atol = atol
        self.isolate = isolate
        self.timeout = timeout
        _check_parameters(interface, substeps, dt, isolate, timeout)
        _check_solver(solver, rtol, atol)
        spec = read_spec(
            path, dt, inputs, outputs, self.start_values, interface, substeps, solver, rtol, atol
        )
        super().__init__(
            inputs=[m.port for m in spec.inputs],
            outputs=[m.port for m in spec.outputs],
            feedthrough=spec.feedthrough,
            sample_time=dt,
        )
        #: The FMU's model description (fmpy.model_description.ModelDescription).
        self.model_description = spec.md
        #: The FMI interface run: ``CoSimulation`` or ``ModelExchange``.
        self.kind = spec.kind
        if isolate:
            from fmu.isolation.client import IsolatedRun

            self._run = IsolatedRun(spec, self.parameters(), timeout or DEFAULT_TIMEOUT)
        else:
            self._run = FMURun(spec)
        self._finalizer = weakref.finalize(self, self._run.close)

    def prepare(self) -> None:
        """Unpack the FMU and load its binary now rather than at the first hit of a run.

        Loading runs the FMU's code (its library constructors); an isolated
        block starts its child process, which loads it there.
        """
        self._run.prepare()

    def close(self) -> None:
        """Free the FMU instance and remove its unpacked folder (also done when collected)."""
        self._finalizer()

    def initial_state(self) -> tuple:
        return (0,)

    def output(self, t, state, inputs):
        return self._run.output(t, state, inputs)

    def update(self, t, state, inputs):
        return self._run.update(t, state, inputs)


def _check_parameters(
    interface: str, substeps: int, dt: float, isolate: bool, timeout: float | None
) -> None:
    if interface not in INTERFACES:
        raise ParameterError(f"fmu: interface must be one of {', '.join(INTERFACES)}")
    if not isinstance(substeps, int) or isinstance(substeps, bool) or substeps < 1:
        raise ParameterError(f"fmu: substeps must be a positive integer, got {substeps!r}")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not dt > 0:
        raise ParameterError(f"fmu: dt (the communication step, s) must be positive: {dt!r}")
    if not isinstance(isolate, bool):
        raise ParameterError(f"fmu: isolate must be true or false, got {isolate!r}")
    if timeout is not None:
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
            raise ParameterError(f"fmu: timeout (s) must be a positive number, got {timeout!r}")
        if not isolate:
            raise ParameterError(
                "fmu: timeout applies to an isolated FMU only; it cannot be given with "
                "isolate: false"
            )


def _check_solver(solver: str, rtol: float, atol: float) -> None:
    """Refuse an unknown model-exchange method or a tolerance that is not a positive number."""
    if solver not in SOLVERS:
        raise ParameterError(f"fmu: solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    for name, value in (("rtol", rtol), ("atol", atol)):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or not value > 0
        ):
            raise ParameterError(f"fmu: {name} must be a positive number, got {value!r}")
    if rtol < 1e-14:
        raise ParameterError(f"fmu: rtol {rtol!r} is below what float64 resolves (1e-14)")
