"""An FMU's run inside this process: its unpacked folder, its instance, and the hot path.

:class:`FMURun` follows the engine's communication-step counter ``n`` (the
block's whole engine state). Nothing happens when it is made. At the first
call of a run (``n = 0``) it unpacks the FMU, loads its binary (which runs the
FMU's code), instantiates and initializes it, and prepares the two closures
that the block's ``output`` and ``update`` call, :attr:`FMURun.output` and
:attr:`FMURun.update`: set the inputs, read the outputs; set the inputs if they
changed, ``DoStep``. A request for a step it is not at is an error (an FMU's
state cannot be rewound).

After a failure, or after the FMU asked to end the simulation, the run answers
every later call for that step with the same error (the FMU is not called
again) until a run starts again at ``n = 0``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from blocks.errors import SimulationError, StopRequested
from fmu.archive import extract_safely, remove_folder
from fmu.channels import Channel
from fmu.cosim import do_step_function
from fmu.fast_path import fast_kernels
from fmu.instance import FMUInstance
from fmu.model_exchange import ModelExchangeStepper
from fmu.spec import FMUSpec
from fmu.transfer import channels, make_read, make_send

Kernel = Callable[[float, tuple, Sequence], tuple]


class FMURun:
    """One fmu block's FMU, run in this process; ``output``/``update`` are swapped per phase."""

    def __init__(self, spec: FMUSpec) -> None:
        self.spec = spec
        self.label = spec.label
        self.folder = None
        self.inst: FMUInstance | None = None
        #: A model-exchange FMU's integrator in this run (its events, its work); else None.
        self.stepper: ModelExchangeStepper | None = None
        #: Communication steps the FMU has taken in this run.
        self.n = 0
        self.closed = False
        #: The outputs of the last ``output`` call (answered again after a stop request).
        self.last: tuple | None = None
        self.output: Kernel = self._resync_output
        self.update: Kernel = self._resync_update

    # -- life ---------------------------------------------------------------------------------

    def prepare(self) -> None:
        """Unpack the FMU and load its binary (this runs the FMU's code); done once."""
        if self.closed:
            raise SimulationError(f"FMU {self.label}: the block was closed (close() was called)")
        if self.folder is None:
            self.folder = extract_safely(self.spec.path)
        if self.inst is None:
            self.inst = FMUInstance(self.label, self.spec.md, str(self.folder), self.spec.kind)

    def start(self, t: float, inputs: Sequence) -> None:
        """Instantiate and initialize afresh at time ``t`` (s), the inputs at their values there."""
        check_single_member(self.label, inputs)
        self.output, self.update = self._resync_output, self._resync_update
        if self.inst is not None and self.inst.component is not None:
            self.inst.free()  # a second run: a fresh instance, as in the first
            self.inst = None
        self.stepper = None
        self.prepare()
        inst = self.inst
        inst.instantiate()
        spec = self.spec
        if inst.cs:
            send = make_send(inst, spec.inputs)
        else:  # discrete inputs are set in event mode: the stepper knows the FMU's mode
            stepper = ModelExchangeStepper(inst, spec.substeps, spec.solver, spec.rtol, spec.atol)
            send = stepper.input_sender(spec.inputs)
        flat = [x for u in inputs for x in u]
        inst.initialize(t, lambda: _set_starts(inst, spec), lambda: send(flat))
        if inst.cs:
            step = do_step_function(inst, spec.dt)
        else:
            self.stepper = stepper
            stepper.start(t)

            def step(t: float, advance=stepper.advance, h=spec.dt) -> None:
                advance(t, h)

        self.n = 0
        fast = inst.cs and fast_channels(inst, spec)
        if fast:
            self.output, self.update = fast_kernels(
                self, inst, *fast, len(spec.inputs), step, spec.dt
            )
        else:
            self._kernels(send, make_read(inst, spec.outputs), step)

    def _kernels(self, send, read, step) -> None:
        """Install the general closures for a started instance (any types, model exchange)."""
        run = self
        ports = len(self.spec.inputs)
        has_inputs = ports > 0
        flatten = _first if ports == 1 else _flatten
        sent = [None]  # the inputs last written

        def output(t: float, state: tuple, inputs: Sequence) -> tuple:
            if state[0] != run.n:
                return run._resync_output(t, state, inputs)
            try:
                if has_inputs:
                    flat = flatten(inputs)
                    send(flat)
                    sent[0] = flat[:]  # a copy, should the engine reuse its lists
                values = read()
            except Exception as exc:
                run._answer_with(exc, exc)
                raise
            run.last = values
            return values

        def update(t: float, state: tuple, inputs: Sequence) -> tuple:
            if state[0] != run.n:
                return run._resync_update(t, state, inputs)
            try:
                if has_inputs:
                    flat = flatten(inputs)
                    if flat != sent[0]:  # a non-feedthrough input changed since output()
                        send(flat)
                        sent[0] = flat[:]  # a copy, should the engine reuse its lists
                step(t)
            except Exception as exc:  # a failure, or the FMU's request to end (StopRequested)
                run._answer_with(None, exc)
                raise
            run.n += 1
            return (run.n,)

        self.output, self.update = output, update

    # -- following the engine -----------------------------------------------------------------

    def _resync_output(self, t: float, state: tuple, inputs: Sequence) -> tuple:
        self._resync(t, state[0], inputs)
        return self.output(t, state, inputs)

    def _resync_update(self, t: float, state: tuple, inputs: Sequence) -> tuple:
        self._resync(t, state[0], inputs)
        return self.update(t, state, inputs)

    def _resync(self, t: float, n: int, inputs: Sequence) -> None:
        """Start the FMU at n = 0; refuse any other step than the one it is at."""
        if n == 0:
            self.start(t, inputs)
        else:
            raise SimulationError(
                f"FMU {self.label}: the engine asked for communication step {n} (t = {t:g} s) "
                f"but the FMU is at step {self.n}; an FMU block runs forwards only and cannot "
                "be re-run from an old state (run again from t = 0)"
            )

    def _answer_with(self, output_error: Exception | None, update_error: Exception) -> None:
        """After a failure (or a stop request) at this step: never call the FMU again for it.

        ``output`` answers with ``output_error`` again, or (when the failure came
        from ``update``) with the outputs it gave; ``update`` with ``update_error``;
        a run that starts again at n = 0 starts the FMU afresh. Only the messages
        are kept (not the errors, whose tracebacks would keep the diagram alive).
        """
        run, n, last = self, self.n, self.last
        again_output = _again(output_error) if output_error is not None else None
        again_update = _again(update_error)

        def output(t: float, state: tuple, inputs: Sequence) -> tuple:
            if state[0] == n and again_output is not None:
                raise again_output()
            if state[0] == n and last is not None:
                return last
            return run._resync_output(t, state, inputs)

        def update(t: float, state: tuple, inputs: Sequence) -> tuple:
            if state[0] != n:
                return run._resync_update(t, state, inputs)
            raise again_update()

        self.output, self.update = output, update

    def close(self) -> None:
        """Free the instance and remove the unpacked folder; safe to call twice."""
        self.closed = True
        inst, self.inst = self.inst, None
        if inst is not None:
            inst.free()
        folder, self.folder = self.folder, None
        remove_folder(folder)
        self.output, self.update = self._resync_output, self._resync_update


def fast_channels(inst: FMUInstance, spec: FMUSpec):
    """(input channel or None, output channel, output bounds) when all ports are one real type.

    None when the fast path does not apply (other types, more than one FMI type).
    """
    ins = channels(inst, spec.inputs, "input")
    outs = channels(inst, spec.outputs, "output")
    if len(ins) > 1 or len(outs) != 1 or not all(c.real for _, c in ins + outs):
        return None
    bounds, lo = [], 0
    for mp in spec.outputs:
        bounds.append((lo, lo + mp.port.width))
        lo += mp.port.width
    return (ins[0][1] if ins else None, outs[0][1], bounds)


def _again(error: Exception) -> Callable[[], Exception]:
    """A maker of the same error for a later call at the same step (no traceback kept)."""
    if isinstance(error, StopRequested):
        reason = error.reason
        return lambda: StopRequested(reason)
    message = f"{type(error).__name__}: {error}"
    return lambda: SimulationError(f"{message} (an earlier call at this step failed so)")


def _first(inputs: Sequence) -> Sequence:
    return inputs[0]


def _flatten(inputs: Sequence) -> list:
    return [x for u in inputs for x in u]


def _set_starts(inst: FMUInstance, spec: FMUSpec) -> None:
    for var, value in spec.starts:
        values = value if isinstance(value, list) else [value]
        Channel(inst, [var], [len(values)]).set(values)


def check_single_member(label: str, inputs: Sequence) -> None:
    """Refuse a members run: the FMU is one instance, its inputs must be plain numbers.

    Also the isolated block's check, before it sends the inputs to its child process.
    """
    for u in inputs:
        for x in u:
            if not isinstance(x, (int, float)):
                raise SimulationError(
                    f"FMU {label}: an fmu block runs a single member; its input is "
                    f"{type(x).__name__} (a members run gives one value per member)"
                )
