"""Metrics reduced as the rows come equal the same metrics of the whole rows (the stored path).

Two implementations of every metric function: the online reducers
(blocks/sweep/reducers.py, fed block by block through ChunkRows) and
evaluate_metric over the whole signals (blocks/sweep/metrics.py, itself tested
against hand values and python-control in test_metrics.py). Bit-equal, except
the sums (mean, rms, integral, iae, ise, itae), within 1e-13 of the sum of their
terms' magnitudes.
"""

from __future__ import annotations

import tracemalloc
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from blocks.diagram_file import load_diagram
from blocks.engine.members import Members
from blocks.engine.simulator import Simulator
from blocks.sweep import chunk as chunk_module
from blocks.sweep.chunk import run_chunk, with_recorder
from blocks.sweep.chunk_rows import ChunkRows, metric_paths
from blocks.sweep.metrics import evaluate_metric, evaluate_metrics, parse_metric, signal_names
from blocks.sweep.plan import plan_sweep

from .helpers import lag

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"
ROBUSTNESS = DIAGRAMS / "figure1_robustness.yaml"

#: Metrics over a signal s.y of width 2 and per-member windows [w0, w1]: bit-equal ones.
EXACT = [
    "max(abs(s.y[0]))",
    "min(s.y[1])",
    "final(s.y[0])",
    "first_time(s.y[0] >= 0.5)",
    "first_time(s.y[0] > 0, w0, w1)",
    "first_time(s.y[0] > 1e9)",
    "max(s.y[0] if t <= 5 else 0)",
    "max(final(s.y[0]), 1.5)",
    "max(max(s.y[0]), min(s.y[1]), k)",
    "final(s.y[0]) * k - m2",
    "k + 1",
    "overshoot(s.y[0])",
    "overshoot(s.y[0], w0, w1)",
    "overshoot(-s.y[0], 2, 8)",
    "undershoot(s.y[1])",
    "undershoot(s.y[1], w0, w1)",
    "undershoot(-s.y[1], w0, w1)",
    "peak(s.y[0])",
    "peak(s.y[1], w0, w1)",
    "peak_time(s.y[0])",
    "peak_time(s.y[0], w0, w1)",
    "steady_state_error(s.y[0], 1)",
    "steady_state_error(s.y[0], s.y[1], w0, w1)",
    "peak(s.y[0], 20, 30)",  # a window with no row: NaN
    "final(s.y[0] / s.y[1])",
]
#: Metrics that sum rows, each with the metric of the magnitudes of its terms.
SUMS = [
    ("mean(s.y[0])", "mean(abs(s.y[0]))"),
    ("mean(s.y[0], 1, 5)", "mean(abs(s.y[0]), 1, 5)"),
    ("rms(s.y[1], w0, w1)", "rms(s.y[1], w0, w1)"),
    ("integral(s.y[0])", "integral(abs(s.y[0]))"),
    ("integral(s.y[0] * k, w0, w1)", "integral(abs(s.y[0] * k), w0, w1)"),
    ("iae(s.y[0])", "iae(s.y[0])"),
    ("ise(s.y[0], w0, w1)", "ise(s.y[0], w0, w1)"),
    ("itae(s.y[1], w0, w1)", "itae(s.y[1], w0, w1)"),
    ("mean(s.y[0], 20, 30)", "mean(s.y[0], 20, 30)"),  # no row in the window: NaN
]
#: Metrics that take the stored path.
STORED = ["rise_time(s.y[0])", "settling_time(s.y[0], 0, 10, 0.05)", "max(s.y[0] - final(s.y[0]))"]


def responses(members: int, rows: int, seed: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """Rows at 0.01 s of random walks stepping at t = 1 (both ways), and their parameters."""
    rng = np.random.default_rng(seed)
    t = np.arange(rows) * 0.01
    sign = np.where(np.arange(members) % 2, 1.0, -1.0)[:, None, None]
    y = np.cumsum(rng.normal(size=(members, rows, 2)), axis=1) * 0.05
    y = y + sign * (t[None, :, None] > 1.0) * np.array([1.0, -0.5])
    parameters = {
        "k": 2.0,
        "m2": Members(list(rng.uniform(0.5, 3.0, members))),
        "w0": Members(list(rng.uniform(0.0, 3.0, members))),
        "w1": Members(list(rng.uniform(5.0, 9.0, members))),
    }
    return t, y, parameters


def online(texts, t, y, parameters, cuts) -> tuple[ChunkRows, dict, dict]:
    """The metrics of ``y`` fed to ChunkRows in the blocks between ``cuts``."""
    metrics = {f"m{i}": parse_metric(text) for i, text in enumerate(texts)}
    rows = ChunkRows([("s.y", 2)], metrics, parameters, y.shape[0])
    bounds = [0, *cuts, len(t)]
    for a, b in pairwise(bounds):
        rows(t[a:b], y[:, a:b] if y.shape[0] > 1 else y[0, a:b])
    values, failed = rows.metrics()
    return rows, {text: values[f"m{i}"] for i, text in enumerate(texts)}, failed


def whole(text, t, y, parameters) -> np.ndarray:
    return evaluate_metric(parse_metric(text), {"s.y": y}, t, parameters, y.shape[0])


def random_cuts(rng, rows: int, count: int) -> list[int]:
    return sorted(int(c) for c in rng.choice(np.arange(1, rows), count, replace=False))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_online_metrics_equal_the_whole_signals_bit_for_bit(seed):
    t, y, parameters = responses(9, 1001, seed)
    cuts = random_cuts(np.random.default_rng(seed), len(t), 40)
    rows, found, failed = online(EXACT, t, y, parameters, cuts)
    assert not failed and len(rows.online) == len(EXACT)
    for text in EXACT:
        np.testing.assert_array_equal(found[text], whole(text, t, y, parameters), err_msg=text)


@pytest.mark.parametrize("seed", [0, 1])
def test_online_sums_equal_the_whole_signals_to_rounding(seed):
    t, y, parameters = responses(9, 1001, seed)
    cuts = random_cuts(np.random.default_rng(seed), len(t), 40)
    texts = [text for text, _ in SUMS]
    _, found, failed = online(texts, t, y, parameters, cuts)
    assert not failed
    for text, magnitude in SUMS:
        expected = whole(text, t, y, parameters)
        scale = np.abs(whole(magnitude, t, y, parameters))
        assert np.array_equal(np.isnan(found[text]), np.isnan(expected)), text
        ok = ~np.isnan(expected)
        assert np.all(np.abs(found[text] - expected)[ok] <= 1e-13 * scale[ok]), text


def test_blocks_of_one_row_and_one_block_give_the_same():
    t, y, parameters = responses(4, 301, 3)
    texts = EXACT + [text for text, _ in SUMS]
    _, one_block, _ = online(texts, t, y, parameters, [])
    _, single_rows, _ = online(texts, t, y, parameters, list(range(1, len(t))))
    for text in EXACT:
        np.testing.assert_array_equal(single_rows[text], one_block[text], err_msg=text)
        np.testing.assert_array_equal(one_block[text], whole(text, t, y, parameters))
    for text, _ in SUMS:
        np.testing.assert_allclose(single_rows[text], one_block[text], rtol=1e-13, atol=1e-13)


def test_non_finite_rows_give_what_the_whole_signals_give():
    """NaN and inf in some members' rows (a metric's own arithmetic can make them)."""
    t, y, parameters = responses(6, 401, 4)
    y[1, 150, 0] = np.nan
    y[2, 40:, 0] = np.inf
    y[3, 200, 0] = -np.inf
    y[4, :, 1] = 0.0  # no step, and s.y[0] / s.y[1] is ±inf or NaN
    cuts = random_cuts(np.random.default_rng(4), len(t), 25)
    _, found, _ = online(EXACT, t, y, parameters, cuts)
    for text in EXACT:
        np.testing.assert_array_equal(found[text], whole(text, t, y, parameters), err_msg=text)
    texts = [text for text, _ in SUMS]
    _, sums, _ = online(texts, t, y, parameters, cuts)
    for text in texts:
        expected = whole(text, t, y, parameters)
        finite = np.isfinite(expected)
        np.testing.assert_array_equal(sums[text][~finite], expected[~finite], err_msg=text)
        np.testing.assert_allclose(sums[text][finite], expected[finite], rtol=1e-12, err_msg=text)


def test_a_single_run_reduces_as_member_0_of_1():
    t, y, _ = responses(1, 501, 5)
    parameters = {"k": 2.0, "m2": 1.0, "w0": 0.5, "w1": 4.0}
    _, found, failed = online(EXACT, t, y, parameters, [100, 101, 350])
    assert not failed
    for text in EXACT:
        np.testing.assert_array_equal(found[text], whole(text, t, y, parameters), err_msg=text)


def test_stored_metrics_keep_their_signals_and_equal_the_whole_ones():
    t, y, parameters = responses(5, 601, 6)
    rows, found, failed = online(STORED, t, y, parameters, [7, 300, 301, 550])
    assert not failed and not rows.online and len(rows.stored) == len(STORED)
    for text in STORED:
        np.testing.assert_array_equal(found[text], whole(text, t, y, parameters), err_msg=text)


def test_each_metric_says_its_path():
    paths = metric_paths({text: parse_metric(text) for text in EXACT + STORED})
    assert {paths[text] for text in EXACT} == {"online"}
    assert paths["rise_time(s.y[0])"].startswith("stored: rise_time() compares each row")
    assert paths["settling_time(s.y[0], 0, 10, 0.05)"].startswith("stored: settling_time()")
    assert paths["max(s.y[0] - final(s.y[0]))"] == (
        "stored: max() reduces an expression holding another reduction"
    )


def test_a_metric_that_cannot_be_had_fails_with_the_stored_paths_message():
    t, y, parameters = responses(3, 51, 7)
    texts = ["final(s.y[0]) * nope", "max(s.y)", "final(s.y[3])", "max(s.y[0])"]
    _, found, failed = online(texts, t, y, parameters, [20])
    expected, messages = evaluate_metrics(
        {f"m{i}": text for i, text in enumerate(texts)}, {"s.y": y}, t, parameters, 3
    )
    assert failed == messages and set(failed) == {"m0", "m1", "m2"}
    for i, text in enumerate(texts):
        np.testing.assert_array_equal(found[text], expected[f"m{i}"])


def test_kept_rows_are_every_decimate_th_row_whatever_the_blocks():
    t, y, parameters = responses(3, 103, 8)
    rows = ChunkRows([("s.y", 2)], {}, parameters, 3, keep=["s.y"], decimate=7)
    bounds = [0, 5, 6, 20, 21, 22, 60, 103]
    for a, b in pairwise(bounds):
        rows(t[a:b], y[:, a:b])
    np.testing.assert_array_equal(rows.kept()["s.y"], y[:, ::7])


# -- Figure 1's members: the chunk as a sweep runs it, and the same members keeping their rows --


def figure1_metrics(duration: float) -> dict[str, str]:
    """The robustness study's metrics, the default ones (final and largest |x| of each plotted
    component), and sums and time-domain specifications of its signals."""
    plan = plan_sweep(ROBUSTNESS, sets=["ke=1000"], duration=duration, metrics=[])
    figure1 = DIAGRAMS / "figure1.yaml"
    defaults = plan_sweep(figure1, sets=["ke={values: [1000]}"], duration=duration)
    assert defaults.default_metrics and len(defaults.metrics) == 22
    extra = {
        "F_mean": "mean(arm.F[0])",
        "x_rms": "rms(xi.y[0], 1, 9)",
        "F_impulse": "integral(arm.F[0])",
        "xi_iae": "iae(xi.y[0], 0.5, 10)",
        "xi_itae": "itae(xi.y[1])",
        "x_overshoot": "overshoot(arm.x[0])",
        "x_peak_time": "peak_time(arm.x_dot[1])",
        "theta_sse": "steady_state_error(controller.theta_hat[1], m2)",
    }
    return dict(plan.spec.metrics) | dict(defaults.spec.metrics) | extra


def test_a_figure1_chunk_equals_its_members_run_keeping_the_rows(monkeypatch):
    duration = 1.5
    metrics = figure1_metrics(duration)
    sets = ["ke={logspace: [2, 5, 3]}", "m2={linspace: [0.5, 3.0, 2]}"]
    plan = plan_sweep(ROBUSTNESS, sets=sets, duration=duration, metrics=metrics, engine="compiled")
    task = plan.tasks[0]
    monkeypatch.setattr(chunk_module, "BLOCK_BYTES", 6 * 8 * 2000)  # blocks of a few ticks
    result = run_chunk(task)
    assert result.errors == [None] * task.members and result.engine == "compiled"

    parsed = {name: parse_metric(text) for name, text in task.metrics.items()}
    needed = sorted(set().union(*(signal_names(e) for e in parsed.values())))
    file = load_diagram(
        ROBUSTNESS,
        overrides={name: Members(list(v)) for name, v in task.values.items()},
        duration=duration,
    )
    sim = Simulator(with_recorder(file.diagram, needed), base_step=file.base_step)
    results = sim.run(duration)
    signals = {name: results[name] for name in needed}
    expected, failed = evaluate_metrics(parsed, signals, results.t, file.parameters, task.members)
    assert not failed
    sums = {"F_mean", "x_rms", "F_impulse", "xi_iae", "xi_itae"}
    for name in metrics:
        if name in sums:
            np.testing.assert_allclose(result.metrics[name], expected[name], rtol=1e-13)
        else:
            np.testing.assert_array_equal(result.metrics[name], expected[name], err_msg=name)


def chunk_peak(duration: float) -> int:
    """The most memory a chunk of 8 Figure 1 members allocates while it runs (bytes), handing
    its rows on every 128 ticks (64 KiB)."""
    sets = ["ke={logspace: [2, 5, 4]}", "m2={linspace: [0.5, 3.0, 2]}"]
    plan = plan_sweep(ROBUSTNESS, sets=sets, duration=duration, engine="compiled")
    run_chunk(plan.tasks[0])  # its program loaded
    tracemalloc.start()
    try:
        result = run_chunk(plan.tasks[0])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert result.errors == [None] * 8
    return peak


def test_a_chunks_memory_does_not_grow_with_the_duration(monkeypatch):
    """Rows of 8 members x 8 components are 512 bytes a tick: 3 s more would be 1.5 MB."""
    monkeypatch.setattr(chunk_module, "BLOCK_BYTES", 2**16)
    short, long = chunk_peak(1.0), chunk_peak(4.0)
    assert long < short + 300_000, (short, long)


def test_a_chunk_whose_metrics_read_no_signal_records_nothing_and_measures_them(tmp_path):
    path = tmp_path / "lag.yaml"
    path.write_text(lag(0.01, 0.1, "sweep:\n  metrics:\n    k_twice: 2 * k\n"))
    plan = plan_sweep(path, sets=["k={linspace: [1, 4, 4]}"], engine="interpreted")
    result = run_chunk(plan.tasks[0])
    assert result.errors == [None] * 4
    np.testing.assert_array_equal(result.metrics["k_twice"], [2.0, 4.0, 6.0, 8.0])
