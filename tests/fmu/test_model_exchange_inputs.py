"""Model exchange as FMI prescribes: discrete inputs in event mode, array states, terminate rows.

The gears FMUs (tests/fmu/gears, FMI 2.0; tests/fmu/gears3, FMI 3.0 with the state
an array of three) keep FMI's modes as the standard's Reference FMUs do: a discrete
input (Integer/Int32, Boolean, a Real of variability discrete) set in continuous-time
mode answers Error. Their levels are piecewise linear, x' = u + on * gear * rate
(times i for x[i]), so every method integrates them exactly and the analytic levels
are the reference; FMPy's ``simulate_fmu`` on the same FMU with the same input
signals is the second implementation, compared row by row. FMPy's CVode solver sets
discrete inputs inside its callbacks, in continuous-time mode, which these FMUs
refuse: FMPy runs them with its Euler solver (exact on a piecewise-linear level).
"""

from __future__ import annotations

import fmpy
import numpy as np
import pytest

from blocks.engine import Diagram, Simulator
from blocks.errors import BlockFailure
from blocks.library import Constant, Step
from fmu.block import FMUBlock

from .conftest import build_c_fmu

DT, DURATION, U = 0.1, 2.0, 0.25
#: Input changes: gear 1 -> 3 at 0.5 s, rate 2 -> 0.5 at 1 s, on true -> false at 1.5 s.
GEAR, RATE, ON = (0.5, 1.0, 3.0), (1.0, 2.0, 0.5), (1.5, 1.0, 0.0)


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def gears_fmu(request, tmp_path_factory):
    """The gears FMU, FMI 2.0 (one state) and FMI 3.0 (an array of three states)."""
    name, platform = ("gears", "linux64") if request.param == 2 else ("gears3", "x86_64-linux")
    return build_c_fmu(name, platform, tmp_path_factory.mktemp(name) / f"{name}.fmu")


def width(path) -> int:
    return 3 if path.stem == "gears3" else 1


def gears_run(path, duration=DURATION, isolate=False, **start_values):
    """The gears FMU driven by steps of its discrete inputs and a constant inflow u."""
    d = Diagram()
    block = d.add("g", FMUBlock(str(path), dt=DT, start_values=start_values, isolate=isolate))
    d.add("gear", Step(*GEAR))
    d.add("rate", Step(*RATE))
    d.add("on", Step(*ON))
    d.add("u", Constant(U))
    for name in ("gear", "rate", "on", "u"):
        d.connect(f"{name}.y", f"g.{name}")
    d.record("g.x", "g.events", "g.gear_out", "g.on_out")
    return Simulator(d, fused=False).run(duration), block


def value(step: tuple[float, float, float], t: float, after: bool = True) -> float:
    """A Step's output at t (s); at its step time the new value ``after`` the change."""
    step_time, initial, final = step
    return final if t > step_time or (after and t == step_time) else initial


def slope(t: float) -> float:
    """on * gear * rate from time t (s) on, the inputs as the steps give them."""
    return value(ON, t) * value(GEAR, t) * value(RATE, t)


def exact_levels(times: np.ndarray, n: int) -> np.ndarray:
    """x[i](t) = integral of u + i * slope, from x = 0 (the slope changes on the grid)."""
    x = np.zeros((len(times), n))
    i = np.arange(1, n + 1)
    for k in range(1, len(times)):
        x[k] = x[k - 1] + (times[k] - times[k - 1]) * (U + i * slope(times[k - 1]))
    return x


def fmpy_run(path, stop_time=DURATION, record_events=False, **start_values):
    """FMPy's simulate_fmu on the same FMU with the same input signals."""
    # FMPy's table: a change is two rows at one time, the values before and after it.
    points = [(0.0, True)]
    points += [(step[0], after) for step in (GEAR, RATE, ON) for after in (False, True)]
    points.append((DURATION, True))
    signals = np.array(
        [(t, value(GEAR, t, a), value(RATE, t, a), value(ON, t, a), U) for t, a in points],
        dtype=[("time", float), ("gear", np.int32), ("rate", float), ("on", bool), ("u", float)],
    )
    return fmpy.simulate_fmu(
        str(path),
        fmi_type="ModelExchange",
        solver="Euler",
        step_size=DT,
        output_interval=DT,
        stop_time=stop_time,
        input=signals,
        start_values=start_values,
        output=["x", "events", "gear_out", "on_out"],
        record_events=record_events,
    )


def test_discrete_inputs_are_set_in_event_mode(gears_fmu):
    results, block = gears_run(gears_fmu)
    assert results.status == "completed"
    n = width(gears_fmu)
    assert block._run.stepper.nx == n
    np.testing.assert_allclose(results["g.x"], exact_levels(results.t, n), rtol=0, atol=1e-12)
    # Each change of a discrete input is one event, at its communication point.
    events = block._run.stepper.events
    assert [kind for _, kind in events] == ["input"] * 3
    np.testing.assert_allclose([t for t, _ in events], [GEAR[0], RATE[0], ON[0]], atol=1e-12)
    # The FMU's own count: the update after initialization and one per input event.
    assert results["g.events"][-1, 0] == 4.0
    gear_seen = results["g.gear_out"][:, 0]
    assert gear_seen[results.t < GEAR[0] - 1e-9].tolist() == [1.0] * 5
    assert set(gear_seen[results.t > GEAR[0] - 1e-9].tolist()) == {3.0}
    on_seen = results["g.on_out"][:, 0]
    assert on_seen.tolist() == [1.0 if t < ON[0] - 1e-9 else 0.0 for t in results.t]


def test_rows_equal_fmpy_on_the_same_fmu(gears_fmu):
    ours, _ = gears_run(gears_fmu)
    theirs = fmpy_run(gears_fmu)
    assert len(ours.t) == len(theirs) == 21
    np.testing.assert_allclose(ours.t, theirs["time"], atol=1e-12)
    x = np.asarray(theirs["x"], dtype=float).reshape(len(theirs), -1)
    np.testing.assert_allclose(ours["g.x"], x, rtol=0, atol=1e-12)
    for name in ("events", "gear_out", "on_out"):
        np.testing.assert_array_equal(ours[f"g.{name}"][:, 0], theirs[name].astype(float))


def test_discrete_inputs_in_an_isolated_fmu(gears_fmu):
    results, _ = gears_run(gears_fmu, duration=0.6, isolate=True)
    assert results.status == "completed"
    np.testing.assert_allclose(
        results["g.x"], exact_levels(results.t, width(gears_fmu)), rtol=0, atol=1e-12
    )


def test_a_terminate_request_at_a_communication_point_keeps_its_row(gears_fmu):
    """stop_at = 0.7 s, a time event on the grid: the row at 0.7 s exists, as FMPy's does."""
    results, _ = gears_run(gears_fmu, stop_at=0.7)
    assert results.status == "stopped"
    meta = results.metadata
    assert abs(meta["stop_time"] - 0.7) < 1e-12
    assert "asked to end the simulation at t = 0.7 s (the event update" in meta["stop_reason"]
    assert "t reached stop_at" in meta["stop_reason"]  # the FMU's log message
    np.testing.assert_allclose(results.t, np.arange(8) * DT, atol=1e-12)
    theirs = fmpy_run(gears_fmu, record_events=True, stop_at=0.7)
    # FMPy records a row before each event as well (at 0.5 s too): the last row of each
    # time is the one after its events. At 0.7 s it has the event's row only, then stops;
    # nothing changed at that event.
    theirs = theirs[np.r_[np.diff(theirs["time"]) > 0, True]]
    np.testing.assert_allclose(theirs["time"], results.t, atol=1e-12)
    x = np.asarray(theirs["x"], dtype=float).reshape(len(theirs), -1)
    np.testing.assert_allclose(results["g.x"], x, rtol=0, atol=1e-12)


def test_a_terminate_request_within_a_step_ends_at_the_step_start(gears_fmu):
    """x reaches x_stop = 1 at t = 1/2.25 s (x[3]: 1/6.25 s), inside a step: no row there."""
    results, _ = gears_run(gears_fmu, x_stop=1.0)
    n = width(gears_fmu)
    t_event = 1.0 / (U + n * 2.0)  # the fastest level, at slope 2 before 0.5 s
    start = np.floor(t_event / DT) * DT
    assert results.status == "stopped"
    meta = results.metadata
    assert abs(meta["stop_time"] - start) < 1e-12
    said = f"at t = {t_event:g} s, within the communication step from t = {start:g} s"
    assert said in meta["stop_reason"]
    assert results.t[-1] == pytest.approx(start, abs=1e-12)


def test_fmi3_array_states_that_are_not_finite_are_named_by_element(tmp_path):
    path = build_c_fmu("gears3", "x86_64-linux", tmp_path / "gears3.fmu")
    d = Diagram()
    d.add("g", FMUBlock(str(path), dt=DT, start_values={"rate": 1e308, "on": True, "gear": 3}))
    d.add("u", Constant(U))
    d.connect("u.y", "g.u")
    d.add("gear", Constant(3.0))
    d.add("rate", Constant(1e308))
    d.add("on", Constant(1.0))
    for name in ("gear", "rate", "on"):
        d.connect(f"{name}.y", f"g.{name}")
    d.record("g.x")
    with pytest.raises(BlockFailure) as failure:
        Simulator(d, fused=False).run(1.0)
    assert "der(x[1]), der(x[2]), der(x[3]) is not finite" in str(failure.value)
