"""The part of an FMU block's run that lives outside the engine: the instance and its folder.

:class:`FMURun` follows the engine's communication-step counter ``n``: at
``n = 0`` it (re-)instantiates and initializes the FMU, then it advances one
step per update. A request for a step it is not at is an error (an FMU's
state cannot be rewound).
"""

from __future__ import annotations

from collections.abc import Sequence
from ctypes import byref, c_bool, c_double
from pathlib import Path

from blocks.errors import SimulationError
from fmu.archive import remove_folder
from fmu.description import REAL_TYPES, MappedPort
from fmu.instance import Channel, FMUInstance
from fmu.model_exchange import ModelExchangeStepper


class FMURun:
    """An FMU's instance over one run, its unpacked folder, and the channels of its ports."""

    def __init__(
        self,
        label: str,
        md,
        kind: str,
        folder: Path,
        inputs: Sequence[MappedPort],
        outputs: Sequence[MappedPort],
    ) -> None:
        self.label = label
        self.md = md
        self.kind = kind
        self.folder: Path | None = folder
        self.in_vars = [v for m in inputs for v in m.variables]
        self.out_vars = [v for m in outputs for v in m.variables]
        self.all_real = all(v.type in REAL_TYPES for v in self.in_vars + self.out_vars) and (
            len(self.out_vars) > 0
        )
        self.out_bounds: list[tuple[int, int]] = []
        lo = 0
        for m in outputs:
            self.out_bounds.append((lo, lo + m.port.width))
            lo += m.port.width
        self.starts: list = []
        self.substeps = 1
        self.n = 0
        self.started = False
        self.stepper: ModelExchangeStepper | None = None
        #: Co-simulation with Real ports only: the raw ctypes handles of the hot path.
        self.fast: tuple | None = None
        self.last_inputs = None
        self._flags = (c_bool(), c_bool(), c_bool(), c_double())
        self.inst: FMUInstance | None = None
        try:
            self.inst = FMUInstance(label, md, str(folder), kind)
        except BaseException:
            self.close()
            raise

    # -- following the engine -----------------------------------------------------------------

    def follow(self, t: float, n: int, inputs: Sequence) -> None:
        """Make sure the FMU is at communication step ``n``: start it at n = 0, else refuse."""
        if n == 0 and (self.n != 0 or not self.started):
            self.restart(t, inputs)
        elif n != self.n or not self.started:
            raise SimulationError(
                f"FMU {self.label}: the engine asked for communication step {n} (t = {t:g} s) "
                f"but the FMU is at step {self.n}; an FMU block runs forwards only and cannot "
                "be re-run from an old state (run again from t = 0)"
            )

    def restart(self, t: float, inputs: Sequence) -> None:
        """Instantiate and initialize afresh at time ``t`` with the inputs at their values there."""
        if self.inst is None:
            raise SimulationError(f"FMU {self.label}: the block was closed (close() was called)")
        if self.started or self.inst.component is not None:
            self.inst.free()
            self.inst = None
            self.inst = FMUInstance(self.label, self.md, str(self.folder), self.kind)
        self.started = False
        self.fast = None
        self.last_inputs = None
        inst = self.inst
        inst.instantiate()
        self.in_channels = _channels(inst, self.in_vars)
        self.out_channels = _channels(inst, self.out_vars)
        self.real_in = self.in_channels[0][1] if self.in_channels else None
        self.real_out = self.out_channels[0][1] if self.out_channels else None
        flat = [x for u in inputs for x in u]
        inst.initialize(t, self.starts, lambda: self.set_inputs_flat(flat))
        self.n = 0
        if inst.cs:
            self._do_step = inst.function(f"{inst.prefix}DoStep")
            self.stepper = None
            if self.all_real and len(self.in_channels) <= 1:
                self.fast = _fast_handles(inst, self.real_in, self.real_out, self._do_step)
        else:
            self.stepper = ModelExchangeStepper(inst, self.substeps)
            self.stepper.start(t)
        self.started = True

    # -- values -------------------------------------------------------------------------------

    def set_inputs(self, inputs: Sequence) -> None:
        """Write the input ports' values into the FMU."""
        if self.in_channels:
            self.set_inputs_flat([x for u in inputs for x in u])

    def set_inputs_flat(self, flat: list) -> None:
        """Write the inputs' components, flattened in port order."""
        for positions, channel in self.in_channels:
            channel.set(flat if len(self.in_channels) == 1 else [flat[i] for i in positions])

    def read_outputs(self) -> list[float]:
        """The output ports' components, flattened in port order, as floats."""
        values = [0.0] * len(self.out_vars)
        for positions, channel in self.out_channels:
            for i, v in zip(positions, channel.get(), strict=True):
                values[i] = float(v)
        return values

    def step(self, t: float, h: float) -> None:
        """Advance the FMU from ``t`` by one communication step ``h`` (s)."""
        inst = self.inst
        if self.stepper is not None:
            self.stepper.advance(t, h)
        elif inst.fmi3:
            event, terminate, early, last = self._flags
            status = self._do_step(
                inst.component,
                t,
                h,
                True,
                byref(event),
                byref(terminate),
                byref(early),
                byref(last),
            )
            if status > 1:
                inst.fail("fmi3DoStep", status, time=t)
            if terminate.value:
                inst.fail("fmi3DoStep", status, f"asked to terminate at t = {t:g} s", time=t)
        else:
            status = self._do_step(inst.component, t, h, 1)
            if status > 1:
                inst.fail("fmi2DoStep", status, time=t)
        self.n += 1

    def close(self) -> None:
        """Free the instance and remove the unpacked folder; safe to call twice."""
        inst, self.inst = self.inst, None
        if inst is not None:
            inst.free()
        folder, self.folder = self.folder, None
        remove_folder(folder)
        self.started = False


def _channels(inst: FMUInstance, variables) -> list[tuple[list[int], Channel]]:
    groups: dict[str, list[int]] = {}
    for i, v in enumerate(variables):
        groups.setdefault(v.type, []).append(i)
    return [(pos, Channel(inst, [variables[i] for i in pos])) for pos in groups.values()]


def _fast_handles(inst: FMUInstance, real_in: Channel | None, real_out: Channel, do_step):
    """The raw handles: component, setReal, its vrs, values, count, getReal, ..., doStep."""
    if real_in is None:
        in_part = (None, None, None, 0)
    else:
        in_part = (inst.function(real_in.set_name), real_in.vrs, real_in.values, real_in.size)
    out_part = (inst.function(real_out.get_name), real_out.vrs, real_out.values, real_out.size)
    return (inst.component, *in_part, *out_part, do_step)
