"""One co-simulation communication step, ``DoStep``, and the FMU's request to end the run.

An FMU may ask the host to end the simulation: in FMI 2.0 ``fmi2DoStep``
returns Discard and ``fmi2GetBooleanStatus(fmi2Terminated)`` is true; in FMI 3.0
``fmi3DoStep`` sets ``terminateSimulation``. That is a normal end, not a
failure: the step raises :class:`blocks.errors.StopRequested` with the reason
(the simulator keeps the rows up to this tick and marks the run ``stopped``).
Any other status above Warning is an :class:`~fmu.errors.FMUError`.
"""

from __future__ import annotations

from collections.abc import Callable
from ctypes import byref, c_bool, c_double, c_int

from blocks.errors import StopRequested
from fmu.instance import FMUInstance

#: ``fmi2StatusKind`` of the "terminated" Boolean status (FMI 2.0 section 4.2.3).
FMI2_TERMINATED = 3
DISCARD = 2


def do_step_function(inst: FMUInstance, h: float) -> Callable[[float], None]:
    """``step(t)``: advance the instance from ``t`` by ``h`` (s), every status checked."""
    do_step = inst.function(f"{inst.prefix}DoStep")
    component = inst.component
    if inst.fmi3:
        event, early = byref(c_bool()), byref(c_bool())
        terminate = c_bool()
        last = byref(c_double())
        terminate_ref = byref(terminate)

        def step3(t: float) -> None:
            status = do_step(component, t, h, True, event, terminate_ref, early, last)
            if status > DISCARD or (status == DISCARD and not terminate.value):
                inst.fail("fmi3DoStep", status)
            if terminate.value:
                raise _stop(inst, t, "fmi3DoStep set terminateSimulation")

        return step3

    check = fmi2_step_check(inst)

    def step2(t: float) -> None:
        status = do_step(component, t, h, 1)
        if status:
            check(status, t)

    return step2


def fmi2_step_check(inst: FMUInstance) -> Callable[[int, float], None]:
    """``check(status, t)``: what a non-OK status of ``fmi2DoStep`` from ``t`` means.

    Warning passes; Discard with ``fmi2Terminated`` true is the FMU's request to
    end the run (StopRequested); anything else above Warning is an FMUError.
    """
    component = inst.component
    get_status = inst.function("fmi2GetBooleanStatus")
    terminated = c_int()

    def check(status: int, t: float) -> None:
        if status == DISCARD:
            terminated.value = 0
            if get_status(component, FMI2_TERMINATED, byref(terminated)) <= 1 and terminated.value:
                raise _stop(inst, t, "fmi2DoStep returned Discard and fmi2Terminated is true")
        if status > 1:
            inst.fail("fmi2DoStep", status)

    return check


def _stop(inst: FMUInstance, t: float, how: str) -> StopRequested:
    said = f"; the FMU logged: {inst.log[-1]}" if inst.log else ""
    return StopRequested(
        f"FMU {inst.label} asked to end the simulation in the step from t = {t:g} s ({how}){said}"
    )
