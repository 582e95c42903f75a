"""The blocks engineers reach for, each against a closed form, numpy or scipy.

Each block is driven by hand (its ``output``/``update``, no engine) and compared with a
formula written here independently of the block's own (numpy, scipy, ``decimal``, or a
textbook loop with Python ``if``s); then one diagram with every one of them runs
interpreted, as generated Python and numba-compiled and must give the same bits, and a
members run must equal its single runs.
"""

from __future__ import annotations

import math
from decimal import ROUND_HALF_UP, Decimal

import numpy as np
import pytest
import scipy.interpolate
import scipy.signal

from blocks import Diagram, Members, Simulator
from blocks.errors import ParameterError
from blocks.library import (
    Abs,
    Backlash,
    Chirp,
    DeadZone,
    FirstOrderHold,
    Lookup2D,
    Max,
    Min,
    MovingAverage,
    Mux,
    Pulse,
    Quantizer,
    Ramp,
    RateLimiter,
    Relay,
    Selector,
    Sine,
    Square,
    Switch,
    TransportDelay,
    block_class,
)
from tests.library.driving import H, drive, out

RNG = np.random.default_rng(20240614)


def source(block, ticks=400):
    """A source's outputs at t = k·H (the engine's times), k = 0 .. ticks − 1, and t."""
    t = np.arange(ticks) * H
    return np.array([block.output(k * H, (), [])[0] for k in range(ticks)]), t


# -- stateless math ----------------------------------------------------------------------------


def test_abs_is_numpys_abs():
    u = RNG.normal(size=(50, 3))
    assert np.array_equal(drive(Abs(width=3), u), np.abs(u))
    assert math.copysign(1.0, out(Abs(), [-0.0])[0]) == 1.0


def test_min_and_max_are_numpys_elementwise_and_over_components():
    a, b, c = RNG.normal(size=(3, 40, 2))
    assert np.array_equal(drive(Min(width=2), a, b), np.minimum(a, b))
    assert np.array_equal(drive(Max(count=3, width=2), a, b, c), np.maximum(np.maximum(a, b), c))
    u = RNG.normal(size=(40, 5))
    assert np.array_equal(drive(Min(count=1, width=5), u)[:, 0], u.min(axis=1))
    assert np.array_equal(drive(Max(count=1, width=5), u)[:, 0], u.max(axis=1))
    assert Max(count=1, width=5).output_port("y").width == 1
    # Python's min/max with NaN: passed on first, skipped later.
    assert math.isnan(out(Min(), [math.nan], [1.0])[0]) and out(Min(), [1.0], [math.nan])[0] == 1.0


def test_dead_zone_is_u_minus_its_clip():
    u = RNG.uniform(-2.0, 2.0, (200, 2))
    lower, upper = np.array([-0.5, -0.1]), np.array([0.3, 0.8])
    expected = u - np.clip(u, lower, upper)
    assert np.allclose(drive(DeadZone(lower.tolist(), upper.tolist(), width=2), u), expected)
    assert out(DeadZone(), [0.3]).tolist() == [0.0]
    assert out(DeadZone(), [1.25]).tolist() == [0.75]
    assert out(DeadZone(), [-2.0]).tolist() == [-1.5]


def half_away(x: float) -> float:
    """x rounded to a whole number, ties away from zero, exactly (decimal of the float)."""
    return float(Decimal(x).quantize(Decimal(1), rounding=ROUND_HALF_UP))


def test_quantizer_rounds_half_away_from_zero_as_decimal_does():
    q = 0.25
    u = np.concatenate(
        [
            RNG.uniform(-3.0, 3.0, 300),
            np.arange(-12, 13) * q / 2,  # every half step: the ties
            [0.49999999999999994 * q, -0.49999999999999994 * q, 1e-300, -1e-300],
        ]
    )
    y = drive(Quantizer(q), u)[:, 0]
    expected = np.array([q * half_away(x / q) for x in u])
    assert np.array_equal(y, expected)
    assert out(Quantizer(0.5), [0.74]).tolist() == [0.5]
    assert out(Quantizer(0.5), [0.75]).tolist() == [1.0]
    assert out(Quantizer(0.5), [-0.25]).tolist() == [-0.5]
    assert out(Quantizer(), [2.5]).tolist() == [3.0]  # numpy's round gives 2.0 (half to even)


def test_switch_is_numpys_where():
    u1, u3 = RNG.normal(size=(2, 100, 2))
    control = RNG.uniform(-1.0, 1.0, (100, 1))
    control[:5, 0] = 0.25  # at the threshold exactly
    y = drive(Switch(threshold=0.25, width=2), u1, control, u3)
    assert np.array_equal(y, np.where(control >= 0.25, u1, u3))
    y = drive(Switch(threshold=0.25, criterion=">", width=2), u1, control, u3)
    assert np.array_equal(y, np.where(control > 0.25, u1, u3))
    assert out(Switch(), [1.0], [math.nan], [2.0]).tolist() == [2.0]


def test_selector_is_numpys_indexing():
    u = RNG.normal(size=(20, 5))
    indices = [4, 0, 0, 2]
    assert np.array_equal(drive(Selector(indices, width=5), u), u[:, indices])
    assert Selector(indices, width=5).output_port("y").width == 4


# -- stateful blocks ---------------------------------------------------------------------------


def test_rate_limiter_ramps_at_its_rates_and_then_follows():
    dt, R, F = 0.1, 2.0, -1.0
    u = np.r_[np.ones(10), np.zeros(15)]  # a unit step up, then back down at hit 10
    y = drive(RateLimiter(R, F, dt), u)[:, 0]
    k = np.arange(25)
    expected = np.where(
        k < 10, np.minimum(R * dt * (k + 1), 1.0), np.maximum(1.0 + F * dt * (k - 9), 0.0)
    )
    assert np.allclose(y, expected, rtol=0, atol=1e-12)
    assert y[4] == 1.0 and y[-1] == 0.0  # it reaches u exactly
    # A random input: every change is within the rates, and y = u wherever u was in reach.
    u = np.cumsum(RNG.normal(0.0, 0.04, 300))  # a random walk, often within reach
    y = drive(RateLimiter(3.0, -5.0, 0.01, initial=0.2), u)[:, 0]
    change = np.diff(np.r_[0.2, y])
    assert np.all(change <= 3.0 * 0.01 + 1e-15) and np.all(change >= -5.0 * 0.01 - 1e-15)
    reach = (u - np.r_[0.2, y[:-1]] <= 0.03) & (u - np.r_[0.2, y[:-1]] >= -0.05)
    assert np.array_equal(y[reach], u[reach]) and 50 < reach.sum() < 250
    assert np.array_equal(drive(RateLimiter(math.inf, -math.inf, 0.01), u)[:, 0], u)


def hand_relay(u, on, off, y_on, y_off, state=False):
    ys = []
    for x in u:
        if x >= on:
            state = True
        elif x <= off:
            state = False
        ys.append(y_on if state else y_off)
    return np.array(ys)


def test_relay_has_hysteresis():
    u = 1.2 * np.sin(np.linspace(0.0, 6 * math.pi, 300)) + RNG.normal(0.0, 0.2, 300)
    y = drive(Relay(0.5, -0.3, 2.0, -1.0), u)[:, 0]
    assert np.array_equal(y, hand_relay(u, 0.5, -0.3, 2.0, -1.0))
    assert len(np.unique(y)) == 2
    y = drive(Relay(0.5, -0.5), [0.0, 0.6, 0.2, -0.4, -0.6, 0.3])[:, 0]
    assert y.tolist() == [0.0, 1.0, 1.0, 1.0, 0.0, 0.0]
    assert drive(Relay(initially_on=True), [0.0])[0, 0] == 1.0


def hand_backlash(u, width, y):
    ys = []
    for x in u:
        if x > y + width / 2:
            y = x - width / 2
        elif x < y - width / 2:
            y = x + width / 2
        ys.append(y)
    return np.array(ys)


def test_backlash_follows_at_one_end_of_its_play():
    t = np.arange(400) * H
    u = np.sin(2 * math.pi * t)
    y = drive(Backlash(0.4, initial=0.1), u)[:, 0]
    assert np.array_equal(y, hand_backlash(u, 0.4, 0.1))
    # In steady motion the output lags the input by half the play; at a reversal it holds.
    rising = (t > 1.0) & (np.cos(2 * math.pi * t) > 0.0) & (u > -0.5)  # in contact
    assert np.allclose(y[rising], u[rising] - 0.2)
    assert y.max() == pytest.approx(0.8) and y.min() == pytest.approx(-0.8)
    y = drive(Backlash(1.0), [0.0, 1.0, 2.0, 1.5, 1.0, 0.0])[:, 0]
    assert y.tolist() == [0.0, 0.5, 1.5, 1.5, 1.5, 0.5]


def test_transport_delay_shifts_by_whole_ticks():
    u = RNG.normal(size=(50, 2))
    for n in (1, 3, 7):
        y = drive(TransportDelay(n, initial=[0.5, -1.0], width=2), u)
        assert np.array_equal(y[n:], u[:-n]), n
        assert np.array_equal(y[:n], np.tile([0.5, -1.0], (n, 1))), n
    assert not TransportDelay(4).has_direct_feedthrough


def test_moving_average_is_scipys_fir_filter():
    u = RNG.normal(size=(120, 2))
    for n in (1, 4, 9):
        y = drive(MovingAverage(n, width=2), u)
        assert np.allclose(y, scipy.signal.lfilter(np.ones(n) / n, 1.0, u, axis=0), atol=1e-14)
    # Inputs before the start count as ``initial``.
    padded = np.r_[np.full(4, 3.0), u[:, 0]]
    y = drive(MovingAverage(5, initial=3.0), u[:, 0])[:, 0]
    assert np.allclose(y, np.convolve(padded, np.ones(5) / 5, mode="valid"), atol=1e-14)
    assert drive(MovingAverage(4), [4.0, 8.0, 4.0, 8.0, 4.0])[:, 0].tolist() == [1, 3, 4, 6, 6]


@pytest.mark.parametrize("method", ["extrapolate", "interpolate"])
def test_first_order_hold_is_piecewise_linear_through_the_samples(method):
    every = 5  # samples every 5 base steps
    ticks = 60
    k = np.arange(ticks)
    u = np.cos(0.37 * k) + 0.1 * k  # the input at each tick
    y = drive(FirstOrderHold(every * H, method=method, initial=0.4), u)[:, 0]
    j = k // every  # the sample of each tick's period
    samples = u[::every]
    now = samples[j]
    before = np.where(j > 0, samples[np.maximum(j - 1, 0)], 0.4)
    tau = (k % every) / every
    if method == "extrapolate":
        expected = now + (now - before) * tau
    else:
        expected = before + (now - before) * tau
    assert np.allclose(y, expected, rtol=0, atol=1e-12)
    if method == "extrapolate":
        assert np.array_equal(y[::every], samples)  # y = u at each sample
    assert FirstOrderHold(0.05, method).has_direct_feedthrough == (method == "extrapolate")


def test_first_order_hold_of_a_parabola_matches_the_docstring():
    t = np.arange(40) * H
    y = drive(FirstOrderHold(0.1), t**2)[:, 0]
    expected = np.select(
        [t < 0.1 - 1e-12, t < 0.2 - 1e-12, t < 0.3 - 1e-12],
        [0.0 * t, 0.01 + 0.1 * (t - 0.1), 0.04 + 0.3 * (t - 0.2)],
        0.09 + 0.5 * (t - 0.3),
    )
    assert np.allclose(y, expected, atol=1e-12)


def test_lookup_2d_is_scipys_bilinear_interpolation_clamped():
    rows = np.array([-1.0, 0.0, 0.5, 2.0])
    cols = np.array([0.0, 1.0, 3.0])
    table = RNG.normal(size=(4, 3))
    block = Lookup2D(rows.tolist(), cols.tolist(), table.tolist(), width=2)
    u1 = RNG.uniform(-2.0, 3.0, (300, 2))
    u2 = RNG.uniform(-1.0, 4.0, (300, 2))
    y = drive(block, u1, u2)
    reference = scipy.interpolate.RegularGridInterpolator((rows, cols), table, method="linear")
    points = np.stack([np.clip(u1, rows[0], rows[-1]), np.clip(u2, cols[0], cols[-1])], axis=-1)
    assert np.allclose(y, reference(points.reshape(-1, 2)).reshape(300, 2), atol=1e-12)
    for i, r in enumerate(rows):  # exact on the grid points
        for j, c in enumerate(cols):
            assert out(Lookup2D(rows, cols, table), [r], [c])[0] == table[i, j]
    example = Lookup2D([0, 1], [0, 10], [[0, 1], [2, 3]])
    assert out(example, [0.5], [5.0]).tolist() == [1.5]
    assert out(example, [2.0], [-1.0]).tolist() == [2.0]


# -- sources -----------------------------------------------------------------------------------


def test_ramp():
    y, t = source(Ramp(slope=2.0, start_time=1.0, initial=0.5, width=2))
    expected = 0.5 + 2.0 * np.maximum(t - 1.0, 0.0)
    assert np.allclose(y, expected[:, None], atol=1e-12)
    assert np.all(y[t < 1.0] == 0.5)


def test_square_is_scipys_square():
    f, duty, phase = 1.3, 0.3, 0.4
    y, t = source(Square(amplitude=2.0, frequency=f, duty=duty, phase=phase, bias=0.5))
    expected = 0.5 + 2.0 * scipy.signal.square(2 * math.pi * f * t + phase, duty)
    cycles = f * t + phase / (2 * math.pi)
    edges = np.minimum(
        np.abs(cycles - np.round(cycles)), np.abs(cycles - duty - np.round(cycles - duty))
    )
    away = edges > 1e-6  # at an edge scipy's rounding decides; ticks near one are left out
    assert away.sum() > 390
    assert np.array_equal(y[away, 0], expected[away])


def test_pulse_edges_on_ticks_land_on_those_ticks():
    # period 0.1 s, high 30 ms from 50 ms on: ticks 5, 6, 7, 15, 16, 17, ... are high.
    y, t = source(Pulse(amplitude=2.0, period=0.1, duty=0.3, delay=0.05, width=2))
    k = np.arange(len(t))
    expected = np.where((k >= 5) & ((k - 5) % 10 < 3), 2.0, 0.0)
    assert np.array_equal(y, np.stack([expected, expected], axis=1))
    # Against scipy off the edges: a pulse is (square + 1)/2 delayed, with zero before delay.
    y, t = source(Pulse(amplitude=1.5, period=0.37, duty=0.6, delay=0.123))
    reference = np.where(
        t >= 0.123, 1.5 * (scipy.signal.square(2 * math.pi * (t - 0.123) / 0.37, 0.6) + 1) / 2, 0.0
    )
    assert np.array_equal(y[:, 0], reference)


def test_chirp_is_scipys_linear_chirp():
    block = Chirp(amplitude=1.5, f0=0.5, f1=4.0, T=2.5, phase=0.3, bias=-0.2)
    y, t = source(block, 600)  # past T: the sweep goes on
    phi = math.degrees(0.3) - 90.0  # scipy's chirp is a cosine, with its phase in degrees
    expected = 1.5 * scipy.signal.chirp(t, 0.5, 2.5, 4.0, method="linear", phi=phi) - 0.2
    assert np.allclose(y[:, 0], expected, atol=1e-9)


# -- parameters --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("type_name", "parameters", "message"),
    [
        ("min", {"count": 0}, "count must be at least 1"),
        ("dead_zone", {"lower": 1.0, "upper": 0.0}, "lower 1.0 exceeds upper"),
        ("quantizer", {"q": 0.0}, "q must be positive"),
        ("rate_limiter", {"rising": -1.0}, "rising must be non-negative"),
        ("rate_limiter", {"falling": 1.0}, "falling must be non-positive"),
        ("relay", {"on_threshold": 0.0, "off_threshold": 1.0}, "off_threshold 1.0 exceeds"),
        ("backlash", {"deadband": -1.0}, "deadband must be non-negative"),
        ("switch", {"criterion": "=="}, "criterion must be >= or >"),
        ("transport_delay", {"ticks": 0}, "ticks must be at least 1"),
        ("transport_delay", {"ticks": 2.5}, "ticks must be a whole number"),
        (
            "transport_delay",
            {"ticks": 2_500_001, "width": 4},
            "ticks must be at least 1 and at most 2500000",
        ),
        (
            "moving_average",
            {"samples": 10_000_001},
            "samples must be at least 1 and at most 10000000",
        ),
        ("pulse", {"duty": 0.0}, r"duty must lie in \(0, 1\]"),
        ("square", {"frequency": -1.0}, "frequency must be positive"),
        ("chirp", {"T": 0.0}, "T must be positive"),
        ("ramp", {"slope": math.inf}, "slope must be finite"),
        ("lookup_2d", {"table": [[0.0, 1.0]]}, "table must have 2 rows of 2 values"),
        (
            "lookup_2d",
            {"row_breakpoints": [1.0, 0.0]},
            "row_breakpoints must be strictly increasing",
        ),
        ("first_order_hold", {"method": "cubic"}, "method must be extrapolate or interpolate"),
        ("selector", {"indices": [3], "width": 2}, "index 3 is outside u's components 0 to 1"),
    ],
)
def test_bad_parameters_are_refused_naming_the_block(type_name, parameters, message):
    with pytest.raises(ParameterError, match=f"{type_name}: {message}"):
        block_class(type_name)(**parameters)


# -- every engine ------------------------------------------------------------------------------

ENGINES = ("interpreted", "python", "compiled")


def every_block(upper=0.6, rising=4.0, band=0.3) -> Diagram:
    """Every block of this module in one diagram, fed by sines and each other."""
    d = Diagram("reach for")
    d.add("sine", Sine(1.2, 1.7, 0.2, 0.1, width=2))
    d.add("slow", Sine(0.9, 0.45, 1.0, -0.2, width=2))
    d.add("ramp", Ramp(0.8, 0.3, -0.5))
    d.add("pulse", Pulse(1.0, 0.25, 0.4, 0.05))
    d.add("square", Square(0.7, 1.3, 0.3, 0.4, 0.1))
    d.add("chirp", Chirp(1.0, 0.5, 4.0, 1.0, 0.3))
    d.add("abs", Abs(width=2))
    d.add("min", Min(width=2))
    d.add("max", Max(count=1, width=2))
    d.add("dead", DeadZone(-0.2, [0.1, 0.4], width=2))
    d.add("quant", Quantizer([0.25, 0.1], width=2))
    d.add("switch", Switch(0.5, width=2))
    d.add("pick", Selector([1, 0, 1], width=2))
    d.add("limit", RateLimiter(rising, -2.0, 0.02, initial=0.1, width=2))
    d.add("relay", Relay(upper, -0.4, 2.0, -1.0, width=2))
    d.add("lash", Backlash(band, initial=[0.2, -0.1], dt=0.02, width=2))
    d.add("delay", TransportDelay(3, initial=[1.0, 2.0], width=2))
    d.add("avg", MovingAverage(5, initial=0.5, dt=0.02, width=2))
    d.add("foh", FirstOrderHold(0.05, initial=0.3))
    d.add("tri", FirstOrderHold(0.05, method="interpolate", width=2))
    d.add("map", Lookup2D([-1.0, 0.0, 1.0], [-1.0, 1.0, 2.0], [[0, 1, 2], [1, -1, 0], [3, 0.5, 1]]))
    d.add("fast", Mux([1, 1]))
    for a, b in [
        ("sine.y", "abs.u"),
        ("sine.y", "min.u1"),
        ("slow.y", "min.u2"),
        ("sine.y", "max.u"),
        ("slow.y", "dead.u"),
        ("sine.y", "quant.u"),
        ("sine.y", "switch.u1"),
        ("pulse.y", "switch.control"),
        ("slow.y", "switch.u3"),
        ("quant.y", "pick.u"),
        ("square.y", "fast.u1"),
        ("chirp.y", "fast.u2"),
        ("fast.y", "limit.u"),
        ("sine.y", "relay.u"),
        ("slow.y", "lash.u"),
        ("limit.y", "delay.u"),
        ("delay.y", "avg.u"),
        ("ramp.y", "foh.u"),
        ("sine.y", "tri.u"),
        ("chirp.y", "map.u1"),
        ("max.y", "map.u2"),
    ]:
        d.connect(a, b)
    d.record("abs.y", "min.y", "max.y", "dead.y", "quant.y", "switch.y", "pick.y", "limit.y")
    d.record("relay.y", "lash.y", "delay.y", "avg.y", "foh.y", "tri.y", "map.y", "ramp.y")
    d.record("pulse.y", "square.y", "chirp.y")
    return d


def test_every_engine_gives_the_same_bits():
    results = {e: Simulator(every_block(), base_step=H, engine=e).run(2.0) for e in ENGINES}
    ref = results["interpreted"]
    assert results["compiled"].metadata["engine"] == "compiled"
    for engine, res in results.items():
        assert res.signals.keys() == ref.signals.keys()
        for name in ref.signals:
            assert np.array_equal(res[name], ref[name], equal_nan=True), (engine, name)
    # The run exercises the blocks: limits, modes, edges and the table all act.
    for name in ref.signals:
        assert np.ptp(ref[name]) > 0.05, name
    assert set(np.unique(ref["relay.y"])) == {-1.0, 2.0}
    assert np.max(np.abs(np.diff(ref["limit.y"][::2], axis=0))) == pytest.approx(4.0 * 0.02)


def test_a_members_run_equals_the_single_runs():
    values = {"upper": [0.2, 0.6, 0.9], "rising": [1.0, 4.0, 50.0], "band": [0.0, 0.3, 1.0]}
    members = every_block(**{k: Members(v) for k, v in values.items()})
    batch = Simulator(members, base_step=H, engine="interpreted").run(1.0)
    assert batch.members == 3
    for i in range(3):
        diagram = every_block(**{k: v[i] for k, v in values.items()})
        single = Simulator(diagram, base_step=H, engine="interpreted").run(1.0)
        for name in single.signals:
            assert np.array_equal(batch[name][i], single[name]), (name, i)


def test_a_diagram_file_names_the_new_types():
    from blocks.diagram_file import load_text

    text = """\
base_step: 0.01
duration: 0.5
blocks:
  src: {type: chirp, f0: 1, f1: 5, T: 0.5}
  lim: {type: rate_limiter, rising: 2, falling: -2, dt: 0.01}
  rel: {type: relay, on_threshold: 0.2, off_threshold: -0.2}
connections: [src.y -> lim.u, lim.y -> rel.u]
record: [lim.y, rel.y]
"""
    loaded = load_text(text, "reach.yaml")
    res = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    assert res.status == "completed" and np.ptp(res["rel.y"]) == 1.0
    assert isinstance(loaded.diagram.blocks["lim"], RateLimiter)
