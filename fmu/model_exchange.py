"""Model-exchange FMUs integrated by the block: classical RK4, fixed substeps, events at steps.

A model-exchange FMU gives derivatives; the host integrates. Over one
communication step h the block takes ``substeps`` RK4 steps with the inputs
held. After each substep it calls ``CompletedIntegratorStep`` and handles an
event when the FMU asks for one, when a time event falls due (the substep is
shortened to end on it), or when an event indicator changed sign during the
substep. State events are handled at the end of the substep in which they
occurred, not located within it: the error is of the order of the substep.
An FMU that asks to terminate the simulation ends the run normally
(:class:`blocks.errors.StopRequested`), as a co-simulation FMU does.
"""

from __future__ import annotations

import ctypes

from blocks.errors import StopRequested
from fmu.instance import FMUInstance


class ModelExchangeStepper:
    """Advances an initialized model-exchange instance (in event mode) over communication steps."""

    def __init__(self, inst: FMUInstance, substeps: int) -> None:
        self.inst = inst
        self.substeps = substeps
        md = inst.md
        self.nx = nx = len(md.derivatives)
        self.nz = nz = md.numberOfEventIndicators or len(md.eventIndicators)
        self.x = (ctypes.c_double * nx)()
        self.dx = (ctypes.c_double * nx)()
        self.z = (ctypes.c_double * nz)()
        self.z_prev = [0.0] * nz
        self.next_event: float | None = None
        self._derivatives = "getContinuousStateDerivatives" if inst.fmi3 else "getDerivatives"

    def start(self, t: float) -> None:
        """Leave initialization: settle discrete states, enter continuous-time mode."""
        self._event_iteration(t)

    def _event_iteration(self, t: float) -> None:
        inst = self.inst
        self.next_event = None
        while True:
            if inst.fmi3:
                needed, terminate, _, _, defined, when = inst.call("updateDiscreteStates", time=t)
            else:
                needed, terminate, _, _, defined, when = inst.call("newDiscreteStates", time=t)
            if terminate:
                raise _stop(inst, t, "the event update set terminateSimulation")
            if defined:
                self.next_event = when
            if not needed:
                break
        inst.call("enterContinuousTimeMode", time=t)
        if self.nx:
            inst.call("getContinuousStates", self.x, self.nx, time=t)
        if self.nz:
            inst.call("getEventIndicators", self.z, self.nz, time=t)
            self.z_prev = self.z[:]

    def _f(self, t: float, x: list[float]) -> list[float]:
        inst = self.inst
        inst.call("setTime", t, time=t)
        self.x[:] = x
        inst.call("setContinuousStates", self.x, self.nx, time=t)
        inst.call(self._derivatives, self.dx, self.nx, time=t)
        return self.dx[:]

    def advance(self, t: float, h: float) -> None:
        """Integrate from ``t`` to ``t + h`` (s) with the inputs as set."""
        end = t + h
        sub = h / self.substeps
        while t < end - 1e-12 * max(1.0, abs(end)):
            step = min(sub, end - t)
            if self.next_event is not None and t + step > self.next_event > t:
                step = self.next_event - t
            t = self._rk4(t, step)
            inst = self.inst
            enter, terminate = inst.call("completedIntegratorStep", True, time=t)
            if terminate:
                raise _stop(inst, t, "completedIntegratorStep set terminateSimulation")
            crossed = False
            if self.nz:
                inst.call("getEventIndicators", self.z, self.nz, time=t)
                z = self.z[:]
                crossed = any((a > 0) != (b > 0) for a, b in zip(self.z_prev, z, strict=True))
                self.z_prev = z
            timed = self.next_event is not None and t >= self.next_event - 1e-12
            if enter or crossed or timed:
                inst.call("enterEventMode", time=t)
                self._event_iteration(t)

    def _rk4(self, t: float, h: float) -> float:
        x = self.x[:] if self.nx else []
        if self.nx:
            k1 = self._f(t, x)
            k2 = self._f(t + h / 2, [a + h / 2 * b for a, b in zip(x, k1, strict=True)])
            k3 = self._f(t + h / 2, [a + h / 2 * b for a, b in zip(x, k2, strict=True)])
            k4 = self._f(t + h, [a + h * b for a, b in zip(x, k3, strict=True)])
            x = [
                a + h / 6 * (b + 2 * c + 2 * d + e)
                for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)
            ]
        t = t + h
        self.inst.call("setTime", t, time=t)
        if self.nx:
            self.x[:] = x
            self.inst.call("setContinuousStates", self.x, self.nx, time=t)
        return t


def _stop(inst: FMUInstance, t: float, how: str) -> StopRequested:
    said = f"; the FMU logged: {inst.log[-1]}" if inst.log else ""
    return StopRequested(
        f"FMU {inst.label} asked to end the simulation at t = {t:g} s ({how}){said}"
    )
