"""The model-exchange stepper's FMI protocol, on a Python stand-in for an FMI 2.0 instance.

No compiler needed: :class:`FakeModel` answers the calls
:class:`fmu.model_exchange.ModelExchangeStepper` makes (the raw functions of
the solver's right-hand side and indicators, and FMPy-style methods for the
rest) from Python functions, and logs them. The tests check the order of the
calls at a located state event, input events at communication points, step
events, terminate requests (at a communication point, kept for the next step;
within a step, at once), time events on a communication point, models without
states, and the solver's failures.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace

import numpy as np
import pytest

from blocks.engine.solver import STIFF, TOO_MANY_STEPS
from blocks.errors import StopRequested
from fmu import model_exchange
from fmu.errors import FMUSolverError
from fmu.model_exchange import ModelExchangeStepper

Vector = Callable[["FakeModel"], list[float]]


class FakeModel:
    """An FMI 2.0 model-exchange instance in Python, as far as the stepper uses one.

    ``f(m)`` gives the derivatives and ``z(m)`` the event indicators of the model
    ``m`` at ``m.t``, ``m.x`` (and any attribute a test sets, e.g. an input
    ``m.u``); ``update(m)`` is the event update (it may change ``m.x``) and
    returns ``(terminate, next event time or None)``. ``step_event(m)`` answers
    ``CompletedIntegratorStep`` with ``(enterEventMode, terminateSimulation)``.
    ``inputs`` become attributes before anything is evaluated. Every call is
    appended to ``calls`` as its name; ``log`` (the FMU's messages) stays empty.
    """

    fmi3 = False
    prefix = "fmi2"
    label = "fake.fmu"

    def __init__(
        self,
        x0: list[float],
        f: Vector,
        z: Vector,
        update: Callable[[FakeModel], tuple[bool, float | None]] | None = None,
        step_event: Callable[[FakeModel], tuple[bool, bool]] | None = None,
        inputs: dict[str, float] | None = None,
    ) -> None:
        self.__dict__.update(inputs or {})
        self.t = 0.0
        self.x = list(x0)
        self.f, self.z = f, z
        self.update = update or (lambda m: (False, None))
        self.step_event = step_event or (lambda m: (False, False))
        nz = len(z(self))
        derivatives = [
            SimpleNamespace(variable=SimpleNamespace(derivative=SimpleNamespace(name=f"x{i}")))
            for i in range(len(x0))
        ]
        self.md = SimpleNamespace(
            derivatives=derivatives, numberOfEventIndicators=nz, eventIndicators=[]
        )
        self.component = object()
        self.calls: list[str] = []
        self.log: list[str] = []
        self.events: list[float] = []  # the times of the event updates

    # -- the raw functions (the solver's rhs and crossings) ------------------------------------

    def function(self, name: str) -> Callable[..., int]:
        return getattr(self, "_" + name)

    def _fmi2SetTime(self, comp: object, t: float) -> int:
        self.calls.append("SetTime")
        self.t = t
        return 0

    def _fmi2SetContinuousStates(self, comp: object, x, nx: int) -> int:
        self.calls.append("SetContinuousStates")
        self.x = list(x[:nx])
        return 0

    def _fmi2GetDerivatives(self, comp: object, dx, nx: int) -> int:
        self.calls.append("GetDerivatives")
        dx[:nx] = self.f(self)
        return 0

    def _fmi2GetEventIndicators(self, comp: object, z, nz: int) -> int:
        self.calls.append("GetEventIndicators")
        z[:nz] = self.z(self)
        return 0

    def fail(self, call: str, status: int, detail: str | None = None, time=None):
        raise AssertionError(f"{call} failed with {status}")

    # -- the calls through FMUInstance.call -----------------------------------------------------

    def call(self, method: str, *args, time: float | None = None):
        self.calls.append(method)
        if method == "newDiscreteStates":
            self.events.append(self.t)
            terminate, when = self.update(self)
            return False, terminate, False, True, when is not None, when or 0.0
        if method == "getContinuousStates":
            args[0][: args[1]] = self.x
        elif method == "getEventIndicators":
            args[0][: args[1]] = self.z(self)
        elif method == "completedIntegratorStep":
            return self.step_event(self)
        return None


def stepper(model: FakeModel, **options) -> ModelExchangeStepper:
    """A started stepper on ``model`` (its first event update done at t = 0)."""
    s = ModelExchangeStepper(model, options.pop("substeps", 1), **options)
    s.start(0.0)
    return s


def falling(x0: float = 1.0, level: float = 0.25) -> FakeModel:
    """x' = -1 from x0; the indicator x - level crosses zero at t = x0 - level."""
    return FakeModel([x0], lambda m: [-1.0], lambda m: [m.x[0] - level])


def test_a_state_event_is_located_and_handled_in_fmi_order():
    model = falling()  # x = 1 - t: the indicator x - 0.25 crosses zero at t = 0.75
    s = stepper(model)
    for k in range(7):
        s.advance(0.1 * k, 0.1)
    assert s.events == []
    model.calls.clear()
    s.advance(0.7, 0.1)
    ((t_event, kind),) = s.events
    assert kind == "state" and abs(t_event - 0.75) < 1e-12
    assert model.events == [0.0, t_event]  # the start's update, then the event's
    after = model.calls[model.calls.index("completedIntegratorStep") - 2 :]
    assert after[:8] == [
        "SetTime",  # the located time and state, set before the FMU is told
        "SetContinuousStates",
        "completedIntegratorStep",
        "enterEventMode",
        "newDiscreteStates",
        "enterContinuousTimeMode",
        "getContinuousStates",
        "getEventIndicators",
    ]
    assert model.calls.count("completedIntegratorStep") == 2  # at the event and at 0.8
    assert model.calls[-1] == "completedIntegratorStep"
    assert abs(model.t - 0.8) < 1e-15 and abs(model.x[0] - 0.2) < 1e-12


def test_an_input_that_moves_an_indicator_through_zero_is_an_event_at_the_step_start():
    model = FakeModel([0.0], lambda m: [0.0], lambda m: [m.u - 0.5], inputs={"u": 0.0})
    s = stepper(model)
    s.advance(0.0, 0.1)
    assert s.events == []
    model.u = 1.0  # the block sets the inputs, then advances
    s.advance(0.1, 0.1)
    assert s.events == [(0.1, "input")]
    s.advance(0.2, 0.1)
    assert len(s.events) == 1  # the new sign is the reference from then on


def test_a_step_event_from_completed_integrator_step_is_handled_there():
    model = falling(x0=10.0)
    model.step_event = lambda m: (abs(m.t - 0.3) < 1e-9, False)
    s = stepper(model)
    for k in range(5):
        s.advance(0.1 * k, 0.1)
    assert [kind for _, kind in s.events] == ["step"]
    assert abs(s.events[0][0] - 0.3) < 1e-9


def test_terminate_at_a_communication_point_is_raised_by_the_next_step():
    """The request at the step's end t = 0.2 s waits, so that the row at 0.2 s is recorded."""
    model = falling(x0=10.0)
    model.step_event = lambda m: (False, m.t > 0.15)
    s = stepper(model)
    s.advance(0.0, 0.1)
    s.advance(0.1, 0.1)  # completedIntegratorStep at t = 0.2 s asks to terminate
    assert s.stop is not None and abs(s.t - 0.2) < 1e-15
    calls = len(model.calls)
    with pytest.raises(StopRequested, match=r"fake.fmu asked to end.*t = 0.2 s \(completed"):
        s.advance(0.2, 0.1)
    assert len(model.calls) == calls  # the FMU is not called again


def test_terminate_at_an_event_update_on_a_communication_point_waits_too():
    def update(m: FakeModel) -> tuple[bool, float | None]:
        return m.t >= 0.3 - 1e-12, 0.3

    model = FakeModel([1.0], lambda m: [0.0], lambda m: [1.0], update)
    s = stepper(model)
    for k in range(3):
        s.advance(0.1 * k, 0.1)  # the time event at 0.3 s asks to terminate: kept
    assert "enterContinuousTimeMode" not in model.calls[model.calls.index("enterEventMode") :]
    with pytest.raises(StopRequested, match=r"at t = 0.3 s \(the event update"):
        s.advance(0.3, 0.1)


def test_terminate_within_a_step_ends_the_run_at_the_step_start():
    """No row exists at the located event (0.75 s): the run ends with the step from 0.7 s."""
    model = falling()  # the indicator x - 0.25 crosses zero at t = 0.75
    model.update = lambda m: (m.t > 0.5, None)
    s = stepper(model)
    for k in range(7):
        s.advance(0.1 * k, 0.1)
    with pytest.raises(StopRequested) as stop:
        s.advance(0.7, 0.1)
    assert "asked to end the simulation at t = 0.75 s, within the communication step from " in (
        stop.value.reason
    )
    assert "t = 0.7 s" in stop.value.reason and "its last row" in stop.value.reason


def test_a_time_event_on_a_communication_point_is_handled_once_there():
    def update(m: FakeModel) -> tuple[bool, float | None]:
        return False, (0.2 if m.t < 0.2 else None)

    model = FakeModel([1.0], lambda m: [0.0], lambda m: [1.0], update)
    s = stepper(model)
    for k in range(4):
        s.advance(0.1 * k, 0.1)
    assert s.events == [(pytest.approx(0.2, abs=1e-15), "time")]
    assert model.events == [0.0, s.events[0][0]]


@pytest.mark.parametrize("solver", ["dopri5", "dop853", "rk4"])
def test_a_model_without_states_has_its_time_indicators_located(solver):
    model = FakeModel([], lambda m: [], lambda m: [m.t - 0.37])
    s = stepper(model, solver=solver)
    assert s.solver == "rk4"  # nothing to control the error of
    for k in range(5):
        s.advance(0.1 * k, 0.1)
    ((t_event, kind),) = s.events
    assert kind == "state" and abs(t_event - 0.37) < 1e-12


def test_a_stiff_model_is_refused_naming_the_fmu_and_advising():
    model = FakeModel([1.0], lambda m: [-1e5 * (m.x[0] - math.cos(m.t))], lambda m: [1.0])
    s = stepper(model)
    with pytest.raises(FMUSolverError) as error:
        for k in range(100):
            s.advance(0.1 * k, 0.1)
    assert error.value.status == STIFF
    message = str(error.value)
    assert message.startswith("FMU fake.fmu: the dopri5 integration of its continuous states")
    assert "stiff" in message and "co-simulation" in message


def test_too_many_steps_in_one_interval_is_refused(monkeypatch):
    monkeypatch.setattr(model_exchange, "MAX_STEPS", 5)
    model = FakeModel([1.0, 0.0], lambda m: [m.x[1], -(m.x[0])], lambda m: [1.0])
    s = stepper(model, rtol=1e-12, atol=1e-14)
    with pytest.raises(FMUSolverError, match="more than 5 steps") as error:
        s.advance(0.0, 10.0)
    assert error.value.status == TOO_MANY_STEPS


def test_a_harmonic_oscillator_meets_its_tolerance():
    for solver, rtol, bound in (("dopri5", 1e-8, 1e-7), ("dop853", 1e-12, 1e-10)):
        model = FakeModel([1.0, 0.0], lambda m: [m.x[1], -m.x[0]], lambda m: [1.0])
        s = stepper(model, solver=solver, rtol=rtol, atol=rtol * 1e-2)
        for k in range(100):
            s.advance(0.1 * k, 0.1)
        assert np.max(np.abs(s.y - [math.cos(10.0), -math.sin(10.0)])) < bound
