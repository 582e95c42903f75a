"""Model-exchange FMUs integrated by the block with the engine's solver, events located.

A model-exchange FMU gives derivatives and event indicators; the host
integrates. Over one communication step [t, t + dt] the block integrates the
FMU's continuous states with :mod:`blocks.engine.solver` (the same explicit
Runge–Kutta code the engine integrates continuous blocks with), the FMU's
inputs held at the values the block set for the step:

* ``rhs`` sets the time and the continuous states and gets the derivatives;
  ``crossings`` sets them and gets the event indicators (FMI's indicators
  mark an event where they change sign, which is the solver's surface rule).
* ``dopri5`` (default) and ``dop853`` control the local error by ``rtol`` and
  ``atol``, their steps at most dt/substeps; ``rk4`` takes fixed steps of
  dt/substeps (fewer, equal ones where an interval is shorter).
* **State events are located within the step**: the solver finds the earliest
  sign change of an indicator on its dense output to within 1e-12 max(1, |t|) s, stops
  at the right end of the bracket (the indicator already has its new
  sign). The block sets time and states there, calls ``CompletedIntegratorStep``,
  ``EnterEventMode`` and the event iteration (``NewDiscreteStates`` /
  ``UpdateDiscreteStates`` until no more updates are needed), enters
  continuous-time mode again, re-reads the states and indicators (the new
  reference signs) and goes on to the end of the communication step.
* **Time events** (``nextEventTime``) end the solver's interval exactly on them.
* An indicator whose sign changes across a communication point because the
  inputs changed there (not by integration) is an event at that point.
* ``CompletedIntegratorStep`` is called once per interval the solver returns
  from (at a communication point, a time event or a located state event), not
  after each of the solver's internal steps: FMI leaves the choice of the
  integrator's steps to the host, and the solver never goes back behind an
  interval's end (``noSetFMUStatePriorToCurrentPoint`` = true). A step event the
  FMU asks for there (``enterEventMode``) is handled at that point.

Inputs are set as FMI allows in each mode (:meth:`ModelExchangeStepper.input_sender`):
continuous ones (real, variability continuous) whenever they come; discrete ones
(every other type, and reals of variability discrete) only in event mode, so a
change of one is an event at that communication point (FMI 2.0 section 3.1, an
external event; FMI 3.0 allows ``fmi3Set<Type>`` in continuous-time mode for
continuous inputs only). FMI 3.0 array states and indicators count by element.

An FMU that asks to terminate the simulation ends the run normally
(:class:`blocks.errors.StopRequested`), as a co-simulation FMU does. A request
at a communication point (the end of a step, the start, an input event) is
raised by the next :meth:`~ModelExchangeStepper.advance`, so that the row at the
time the FMU asked for is recorded first; a request within a step (a state or
time event inside it) ends the run at the step's start, its last row. An
integration that cannot go on (a derivative not finite, a step too small,
stiffness, too many steps) raises :class:`fmu.errors.FMUSolverError` naming the
FMU, the method, the time and (when not finite) the states.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Sequence

import numpy as np
from fmpy.model_description import ModelVariable

from blocks.engine.solver import (
    CROSSED,
    METHODS,
    NOT_FINITE,
    RK4,
    STATUS_MESSAGES,
    STEP_TOO_SMALL,
    STIFF,
    TOO_MANY_STEPS,
    bind_python,
)
from blocks.errors import StopRequested
from fmu.errors import FMUSolverError
from fmu.instance import FMUInstance
from fmu.ports import REAL_TYPES, MappedPort
from fmu.transfer import Send, channels

#: The integration methods of a model-exchange FMU (the block's ``solver``).
SOLVERS = ("dopri5", "dop853", "rk4")
#: Default method: Dormand–Prince 5(4), error-controlled, with a 4th-order dense output.
DEFAULT_SOLVER = "dopri5"
#: Default relative tolerance of the local error. Tighter than the engine's 1e-6:
#: the step is at most dt anyway (one or two steps per communication step for most
#: plants sampled fast enough), so the tolerance costs steps only where the FMU's
#: dynamics are fast against dt, and a user comparing with a co-simulation FMU or a
#: reference result expects agreement to many digits.
DEFAULT_RTOL = 1e-8
#: Default absolute tolerance of the local error, in the states' units. Below rtol
#: so that states of order 1e-2 (m, rad, bar) are still held to about rtol.
DEFAULT_ATOL = 1e-10
#: Steps (accepted and rejected) the solver may take in one interval before it gives up.
MAX_STEPS = 100_000
#: Events kept in :attr:`ModelExchangeStepper.events` (all are counted).
MAX_EVENTS_KEPT = 10_000
#: From this many states on, the solver's Python binding works on the state as one numpy
#: row (one array operation per stage); below, entry by entry, which measured faster for
#: one and two states (the crossover is a guess: numpy's per-call cost against the loop's).
ROW_STATES = 16

#: What each failing solver status means for an FMU, and what to do (``{max_steps}``:
#: :data:`MAX_STEPS`); other statuses are told by ``STATUS_MESSAGES``.
_FAILURES = {
    STEP_TOO_SMALL: "the step size fell below what float64 resolves: a state may be running "
    "away, or the FMU's derivatives jump without an event indicator to locate the switch, or "
    "rtol/atol are too tight",
    STIFF: "the states are stiff (for 15 steps the explicit method's stability, not its "
    "accuracy, limited the step); use the FMU's co-simulation interface if it has one (its "
    "own solver), or solver rk4 with substeps small enough to be stable",
    TOO_MANY_STEPS: "more than {max_steps} steps (accepted and rejected) in one interval; "
    "loosen rtol/atol, or the FMU may be stiff",
}


class ModelExchangeStepper:
    """Advances an initialized model-exchange instance (in event mode) over communication steps.

    Parameters
    ----------
    inst
        The FMU instance, initialized, still in event mode (:meth:`start` leaves it).
    substeps
        ``rk4``: fixed steps per communication step (step dt/substeps); ``dopri5``
        and ``dop853``: the largest step is dt/substeps. The solver sees a crossing
        only where an indicator has another sign at a step's end than at its start,
        so more substeps guard against an indicator that goes through zero and back
        within one step.
    solver
        ``dopri5``, ``dop853`` or ``rk4`` (see :data:`SOLVERS`).
    rtol, atol
        Relative and absolute tolerance of the local error per state (atol in the
        state's unit); not used by ``rk4``.
    """

    def __init__(
        self,
        inst: FMUInstance,
        substeps: int,
        solver: str = DEFAULT_SOLVER,
        rtol: float = DEFAULT_RTOL,
        atol: float = DEFAULT_ATOL,
    ) -> None:
        self.inst = inst
        self.substeps = substeps
        md = inst.md
        #: Continuous states and event indicators, by element (an FMI 3.0 array counts its
        #: elements, sized by the structural parameters' start values, which stay fixed).
        self.nx = nx = _elements(md.derivatives)
        self.nz = nz = _elements(md.eventIndicators) or (md.numberOfEventIndicators or 0)
        # A model without continuous states has nothing to control the error of: fixed steps
        # (its indicators may still depend on time, and are located so).
        self.solver = solver if nx else "rk4"
        self.method = METHODS[self.solver]
        self.rtol = float(rtol)
        self.atol = float(atol)
        self._x = (ctypes.c_double * max(nx, 1))()
        self._dx = (ctypes.c_double * max(nx, 1))()
        self._z = (ctypes.c_double * max(nz, 1))()
        self._xv = np.ctypeslib.as_array(self._x)[:nx]
        self._dxv = np.ctypeslib.as_array(self._dx)[:nx]
        self._zv = np.ctypeslib.as_array(self._z)[:nz]
        #: The continuous states (the solver integrates this array in place).
        self.y = np.zeros(nx)
        #: The event indicators at the current time: the solver's reference signs.
        self.g = np.zeros(nz)
        self._crossed = np.zeros(nz)
        #: Solver work: accepted steps, rejected steps, derivative calls, indicator calls,
        #: and the stiffness test's two counters (carried from one interval to the next).
        self.stats = np.zeros(6, dtype=np.int64)
        #: Events handled, (time s, kind) with kind ``state``, ``time``, ``step`` or
        #: ``input``; the first :data:`MAX_EVENTS_KEPT`, all counted in ``event_count``.
        self.events: list[tuple[float, str]] = []
        self.event_count = 0
        #: The FMU's next time event (s), or None.
        self.next_event: float | None = None
        #: The time the FMU is at (s): the start, then the end of the last step advanced.
        self.t = 0.0
        #: The FMU's request to end the run at a communication point, raised by the next
        #: :meth:`advance` (after the row at that point was recorded); else None.
        self.stop: StopRequested | None = None
        self._started = False
        self._h = 0.0  # the adaptive solver's proposed next step (s); 0: let it choose
        self._rhs, crossings = self._functions()
        self._integrator = bind_python(self._rhs, crossings, flatten=nx >= ROW_STATES)

    def _functions(self) -> tuple[Callable, Callable]:
        """The solver's ``rhs`` and ``crossings``: the FMU's raw functions, statuses checked.

        They call the binary's functions directly (no FMPy wrapper: they run several
        times per solver step); a status above Warning raises the FMUError naming the
        call (:meth:`FMUInstance.fail`).
        """
        inst, nx, nz = self.inst, self.nx, self.nz
        comp, fail, prefix = inst.component, inst.fail, inst.prefix
        names = (
            "SetTime",
            "SetContinuousStates",
            "GetContinuousStateDerivatives" if inst.fmi3 else "GetDerivatives",
            "GetEventIndicators",
        )
        set_time, set_states, get_derivatives, get_indicators = (
            inst.function(prefix + name) for name in names
        )
        x, dx, z, xv, dxv, zv = self._x, self._dx, self._z, self._xv, self._dxv, self._zv

        def put(t: float, y: np.ndarray) -> None:
            status = set_time(comp, t)
            if status > 1:
                fail(prefix + names[0], status, time=t)
            if nx:
                xv[:] = y
                status = set_states(comp, x, nx)
                if status > 1:
                    fail(prefix + names[1], status, time=t)

        def rhs(t: float, y: np.ndarray, args: object, out: np.ndarray) -> None:
            put(t, y)
            if nx:
                status = get_derivatives(comp, dx, nx)
                if status > 1:
                    fail(prefix + names[2], status, time=t)
                out[:] = dxv

        def crossings(t: float, y: np.ndarray, args: object, out: np.ndarray) -> None:
            put(t, y)
            status = get_indicators(comp, z, nz)
            if status > 1:
                fail(prefix + names[3], status, time=t)
            out[:] = zv

        self._put = put
        return rhs, crossings

    # -- inputs -------------------------------------------------------------------------------

    def input_sender(self, ports: Sequence[MappedPort]) -> Send:
        """``send(flat)``: the input ports' components (flattened, in port order) into the FMU.

        Before :meth:`start` (initialization mode) every input is set. After it,
        continuous inputs are set as they come (continuous-time mode allows it),
        and the discrete ones only when one of them changed, in event mode: the
        FMU enters event mode at :attr:`t`, takes the new values and iterates
        (an event of kind ``input``). Once the FMU has asked to end the run
        nothing more is set.
        """
        groups = channels(self.inst, ports, "input", split=is_discrete_input)
        discrete = _discrete_positions(ports)
        continuous_channels = [(p, c) for p, c in groups if p[0] not in discrete]
        discrete_channels = [(p, c) for p, c in groups if p[0] in discrete]
        positions = sorted(discrete)
        sent: list[list[float] | None] = [None]  # the discrete values last set

        def set_all(chans: list, flat: Sequence[float]) -> None:
            for where, channel in chans:
                channel.set([flat[i] for i in where])

        def send(flat: Sequence[float]) -> None:
            if self.stop is not None:
                return
            set_all(continuous_channels, flat)
            if not discrete_channels:
                return
            values = [flat[i] for i in positions]
            if values == sent[0]:
                return
            if self._started:
                self._input_event(lambda: set_all(discrete_channels, flat))
            else:
                set_all(discrete_channels, flat)
            sent[0] = values

        return send

    # -- events -------------------------------------------------------------------------------

    def start(self, t: float) -> None:
        """Leave initialization: settle discrete states, enter continuous-time mode."""
        self.t = t
        self._started = True
        self._event_iteration(t)

    def _event_iteration(self, t: float, step_start: float | None = None) -> None:
        """Update the discrete states until settled, enter continuous time, re-read x and z.

        ``step_start`` is the start of the communication step when ``t`` lies within
        it (s), None when ``t`` is a communication point (see :meth:`_terminate`).
        """
        inst = self.inst
        self.next_event = None
        while True:
            if inst.fmi3:
                needed, terminate, _, _, defined, when = inst.call("updateDiscreteStates", time=t)
            else:
                needed, terminate, _, _, defined, when = inst.call("newDiscreteStates", time=t)
            if terminate:
                self._terminate(t, "the event update set terminateSimulation", step_start)
                return
            if defined:
                self.next_event = when
            if not needed:
                break
        inst.call("enterContinuousTimeMode", time=t)
        if self.nx:
            inst.call("getContinuousStates", self._x, self.nx, time=t)
            self.y[:] = self._xv
        if self.nz:
            inst.call("getEventIndicators", self._z, self.nz, time=t)
            self.g[:] = self._zv

    def _terminate(self, t: float, how: str, step_start: float | None) -> None:
        """The FMU asked to end the run at ``t`` (s).

        At a communication point (``step_start`` None) the request is kept in
        :attr:`stop` for the next :meth:`advance`: the engine keeps the rows up to
        the tick whose update stops, so the row at ``t`` is recorded (with the
        values after the event) and the run's stop time is ``t``. Within a step
        there is no row at ``t``: the run ends now, at the step's start.
        """
        said = f"; the FMU logged: {self.inst.log[-1]}" if self.inst.log else ""
        asked = f"FMU {self.inst.label} asked to end the simulation at t = {t:g} s"
        if step_start is None:
            self.stop = StopRequested(f"{asked} ({how}){said}")
            return
        raise StopRequested(
            f"{asked}, within the communication step from t = {step_start:g} s ({how}); the "
            f"run ends with that step's start, its last row{said}"
        )

    def _event(self, t: float, kind: str, step_start: float | None = None) -> None:
        """Handle an event at ``t`` (s): enter event mode and iterate."""
        self._count(t, kind)
        self.inst.call("enterEventMode", time=t)
        self._event_iteration(t, step_start)

    def _input_event(self, set_inputs: Callable[[], None]) -> None:
        """A discrete input changed at :attr:`t`: enter event mode, set it, iterate."""
        t = self.t
        self._count(t, "input")
        self.inst.call("enterEventMode", time=t)
        set_inputs()
        self._event_iteration(t)

    def _count(self, t: float, kind: str) -> None:
        if len(self.events) < MAX_EVENTS_KEPT:
            self.events.append((t, kind))
        self.event_count += 1

    def _inputs_moved_an_indicator(self, t: float) -> bool:
        """Whether an indicator changed sign at ``t`` because the inputs changed there.

        Takes the indicators with the new inputs as the reference signs either way.
        """
        if not self.nz:
            return False
        self.inst.call("getEventIndicators", self._z, self.nz, time=t)
        crossed = any(
            (a < 0.0 <= b) or (a > 0.0 >= b) for a, b in zip(self.g, self._zv, strict=True)
        )
        self.g[:] = self._zv
        return crossed

    # -- integration --------------------------------------------------------------------------

    def advance(self, t: float, h: float) -> None:
        """Integrate from ``t`` to ``t + h`` (s) with the inputs as set, handling events.

        Raises the FMU's request to end the run (:class:`StopRequested`) when it
        made one at ``t`` or before, or within this step.
        """
        inst = self.inst
        start, end = t, t + h
        tol = 1e-12 * max(1.0, abs(end))
        max_step = h / self.substeps
        if self.stop is None and self._inputs_moved_an_indicator(t):
            self._event(t, "input")
        if self.stop is not None:
            raise self.stop
        while t < end - tol:
            t1, timed = end, False
            due = self.next_event
            if due is not None and t < due <= end + tol:
                timed = True
                if due < end - tol:
                    t1 = due
            try:
                status, t_end, h_next = self._integrator.advance(
                    self.method, t, t1, self.y, max_step if self.method == RK4 else self._h,
                    None, self.rtol, self.atol, max_step, self.g, self._crossed, self.stats,
                    MAX_STEPS,
                )  # fmt: skip
            except ArithmeticError as exc:  # derivatives so large that the step arithmetic broke
                raise self._failure(NOT_FINITE, t) from exc
            if self.method != RK4:
                self._h = h_next
            if status < 0:
                raise self._failure(status, t_end)
            t = self.t = float(t_end)
            self._put(t, self.y)  # the solver's last call may have been at another point
            within = start if t < end - tol else None  # None: t is the next communication point
            enter, terminate = inst.call("completedIntegratorStep", True, time=t)
            if terminate:
                self._terminate(t, "completedIntegratorStep set terminateSimulation", within)
                return
            if status == CROSSED:
                self._event(t, "state", within)
            elif timed and t >= t1 - tol:
                self._event(t, "time", within)
            elif enter:
                self._event(t, "step", within)
            if self.stop is not None:
                return

    def _failure(self, status: int, t: float) -> FMUSolverError:
        """The error of an interval the solver could not finish (``status`` < 0) at ``t`` (s).

        Its ``time`` is left unset, as an FMI call's error, so that the simulator
        reports it as the block's failure (naming the block and the tick).
        """
        label = self.inst.label
        said = f"; the FMU logged: {self.inst.log[-1]}" if self.inst.log else ""
        head = f"the {self.solver} integration of its continuous states stopped at t = {t:.6g} s"
        if status == NOT_FINITE:
            return FMUSolverError(label, status, f"{head}: {self._not_finite(t)}{said}")
        text = _FAILURES.get(status) or STATUS_MESSAGES.get(status, f"status {status}")
        message = text.format(max_steps=MAX_STEPS).rstrip(".")
        return FMUSolverError(label, status, f"{head}: {message}{said}")

    def _not_finite(self, t: float) -> str:
        """Which states, or derivatives, are infinite or NaN at (``t``, y)."""
        names = _element_names([d.variable.derivative for d in self.inst.md.derivatives])
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(self.y))]
        if bad:
            return "the state " + ", ".join(bad) + " is not finite"
        out = np.zeros(self.nx)
        try:
            self._rhs(t, self.y, None, out)
        except Exception as exc:  # the FMU refused these states: say so
            return f"the FMU refused the derivatives there ({exc})"
        bad = [f"der({names[i]})" for i in np.flatnonzero(~np.isfinite(out))]
        if bad:
            return ", ".join(bad) + " is not finite"
        return (
            "no trial step from there gave finite states, however short (the solution "
            "escapes to infinity, or its numbers overflow float64)"
        )


def is_discrete_input(var: ModelVariable) -> bool:
    """Whether input ``var`` changes only at events (FMI: it is set in event mode).

    Every type but the real ones is discrete; a real is discrete when its
    variability says so (FMPy's rule too).
    """
    return var.type not in REAL_TYPES or var.variability == "discrete"


def _discrete_positions(ports: Sequence[MappedPort]) -> set[int]:
    """The flat input positions (port order) that carry a discrete input."""
    found, position = set(), 0
    for mp in ports:
        for var, size in zip(mp.variables, mp.sizes, strict=True):
            if is_discrete_input(var):
                found.update(range(position, position + size))
            position += size
    return found


def _shape(var: ModelVariable) -> tuple[int, ...]:
    """An FMI 3.0 array's dimensions (as FMPy sized them from start values); () if scalar."""
    return tuple(getattr(var, "shape", None) or ())


def _elements(unknowns: Sequence) -> int:
    """The number of values behind ``ModelStructure`` entries (states, indicators) by element."""
    return sum(math.prod(_shape(u.variable)) for u in unknowns)


def _element_names(variables: Sequence[ModelVariable]) -> list[str]:
    """One name per element: ``x`` for a scalar, ``x[1]``, ``x[2]`` ... for an array."""
    names = []
    for var in variables:
        shape = _shape(var)
        if not shape:
            names.append(var.name)
            continue
        for index in np.ndindex(*shape):
            names.append(f"{var.name}[{','.join(str(i + 1) for i in index)}]")
    return names
