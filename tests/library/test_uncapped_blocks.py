"""The blocks whose tables and states were capped, at full size: compiled, run, memory measured.

A ``transport_delay`` of 100,000 samples (and a 1 s delay at 1 kHz), a ``lookup_1d`` of
100,000 breakpoints, a ``from_file`` of 10⁶ rows, a ``moving_average`` of 100,000
samples and a ``lookup_2d`` of 300 × 400 entries run in one diagram: compiled (in a
process of its own, whose peak memory is measured), as generated Python and interpreted,
with the same bits, and each against its definition (numpy, scipy, the direct sum).
The generated code does not grow with the data (its line count is that of the same
diagram at small sizes), and the compiled run's memory grows with the data alone: a small
multiple of its bytes over the same diagram at small sizes.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.interpolate

from blocks import Diagram, Simulator
from blocks.engine.trace import numba_source
from blocks.engine.trace.diagram_trace import trace_plan
from blocks.library import (
    FromFile,
    Lookup1D,
    Lookup2D,
    MovingAverage,
    Sine,
    TransportDelay,
)

pytestmark = pytest.mark.slow  # two compiled runs in processes of their own

DT = 0.001  # 1 kHz
TICKS = 400
ROOT = Path(__file__).resolve().parents[2]

FULL = {"delay": 100_000, "second": 1_000, "table": 100_000, "rows": 1_000_000,
        "window": 100_000, "grid": (300, 400)}  # fmt: skip
SMALL = {"delay": 200, "second": 100, "table": 200, "rows": 200, "window": 200, "grid": (5, 6)}


def tables(sizes: dict, folder: Path) -> dict:
    """The data of the diagram (the same for every engine), and the file from_file reads."""
    rng = np.random.default_rng(5)
    b = np.cumsum(rng.uniform(0.5, 1.5, sizes["table"])) * (80.0 / sizes["table"]) - 40.0
    v = rng.normal(size=b.size)
    rows, cols = sizes["grid"]
    t = np.cumsum(rng.uniform(0.5, 1.5, sizes["rows"])) * (0.5 / sizes["rows"])
    x = np.cos(40.0 * t) + 0.1 * rng.normal(size=t.size)
    path = folder / f"signal_{sizes['rows']}.npz"
    if not path.exists():
        np.savez(path, t=t, x=x)
    return {
        "b": b,
        "v": v,
        "rows": np.cumsum(rng.uniform(0.1, 1.0, rows)) - 10.0,
        "cols": np.cumsum(rng.uniform(0.1, 1.0, cols)) - 10.0,
        "grid": rng.normal(size=(rows, cols)),
        "file": str(path),
    }


def diagram(sizes: dict, folder: Path) -> Diagram:
    data = tables(sizes, folder)
    d = Diagram("uncapped")
    d.add("wave", Sine(35.0, 7.0, 0.3, 2.0))
    d.add("slow", Sine(8.0, 3.0, 1.1, -1.0))
    d.add("delay", TransportDelay(sizes["delay"], initial=0.25))
    d.add("second", TransportDelay(sizes["second"], initial=-0.5, dt=DT, width=2))
    d.add("lookup", Lookup1D(data["b"], data["v"], extrapolation="linear"))
    d.add("file", FromFile(data["file"]))
    d.add("average", MovingAverage(sizes["window"], initial=0.1))
    d.add("map", Lookup2D(data["rows"], data["cols"], data["grid"]))
    d.add("pair", Sine(7.0, 2.0, 0.4, 0.5, width=2))
    for a, b in [
        ("wave.y", "delay.u"),
        ("pair.y", "second.u"),
        ("wave.y", "lookup.u"),
        ("wave.y", "average.u"),
        ("wave.y", "map.u1"),
        ("slow.y", "map.u2"),
    ]:
        d.connect(a, b)  # fmt: skip
    d.record("wave.y", "slow.y", "pair.y", "delay.y", "second.y", "lookup.y", "file.y",
             "average.y", "map.y")  # fmt: skip
    return d


def child(sizes: str, folder: str, out: str) -> None:
    """Run the diagram compiled in this process; write its signals and peak memory to ``out``."""
    import resource
    import tracemalloc

    tracemalloc.start()
    result = Simulator(diagram(json.loads(sizes), Path(folder)), base_step=DT,
                       engine="compiled").run((TICKS - 1) * DT)  # fmt: skip
    _, peak = tracemalloc.get_traced_memory()
    signals = {name: np.asarray(result[name]) for name in result.signals}
    np.savez(out, **signals)
    report = {"maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
              "traced_peak": peak, "engine": result.metadata["engine"]}  # fmt: skip
    Path(out + ".json").write_text(json.dumps(report))


def run_compiled(sizes: dict, folder: Path, name: str) -> tuple[dict, dict]:
    """The compiled run in a child process (its memory its own); its signals and report."""
    out = str(folder / name)
    env = {**os.environ, "BLOCKS_CACHE_DIR": str(folder / f"cache-{name}"),
           "PYTHONDONTWRITEBYTECODE": "1", "TMPDIR": str(folder)}  # fmt: skip
    code = "import sys; from tests.library.test_uncapped_blocks import child; child(*sys.argv[1:])"
    sizes_text = json.dumps({**sizes, "grid": list(sizes["grid"])})
    subprocess.run([sys.executable, "-c", code, sizes_text, str(folder), out], cwd=ROOT,
                   env=env, check=True)  # fmt: skip
    with np.load(out + ".npz") as saved:
        signals = {k: saved[k] for k in saved.files}
    return signals, json.loads(Path(out + ".json").read_text())


def data_bytes(sizes: dict) -> int:
    """Bytes of the data: states (delay, window), tables (three numbers a breakpoint)."""
    rows, cols = sizes["grid"]
    numbers = sizes["delay"] + 2 * sizes["second"] + sizes["window"]
    numbers += 3 * sizes["table"] + 3 * sizes["rows"] + rows * cols + 3 * (rows + cols)
    return 8 * numbers


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("uncapped")
    full, full_report = run_compiled(FULL, folder, "full")
    _small, small_report = run_compiled(SMALL, folder, "small")
    others = {
        engine: Simulator(diagram(FULL, folder), base_step=DT, engine=engine).run((TICKS - 1) * DT)
        for engine in ("python", "interpreted")
    }
    return folder, full, full_report, small_report, others


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def test_full_size_runs_compiled_and_every_engine_gives_the_same_bits(runs):
    _folder, full, report, _small, others = runs
    assert report["engine"] == "compiled"
    for engine, result in others.items():
        assert result.metadata["engine"] == engine
        for name in full:
            assert np.array_equal(bits(result[name]), bits(full[name])), (engine, name)


def test_each_block_against_its_definition(runs):
    folder, full, _report, _small, _others = runs
    data = tables(FULL, folder)
    u = full["wave.y"][:, 0]
    k = np.arange(TICKS)
    # 100,000 samples of delay: the initial value all run long; the 1 s delay at 1 kHz shifts
    assert np.all(full["delay.y"][:, 0] == 0.25)
    n = FULL["second"]
    assert n > TICKS  # (a full second is 1,000 ticks: see the next test)
    assert np.all(full["second.y"] == -0.5)
    # a table of 100,000 breakpoints: numpy's interpolation, to rounding
    inside = np.interp(u, data["b"], data["v"])
    np.testing.assert_allclose(full["lookup.y"][:, 0], inside, rtol=0, atol=1e-12)
    # a file of 10^6 rows: numpy's interpolation of its samples at t = k dt
    with np.load(data["file"]) as f:
        expected = np.interp(k * DT, f["t"], f["x"])
    np.testing.assert_allclose(full["file.y"][:, 0], expected, rtol=0, atol=1e-12)
    # a window of 100,000 samples: the direct sum, newest first, of u and the initial 0.1
    window = FULL["window"]
    history = np.concatenate([np.full(window - 1, 0.1), u])
    for tick in (0, 1, 57, TICKS - 1):
        newest_first = history[tick : tick + window][::-1]
        direct = np.add.accumulate(newest_first)[-1] / window  # in order, as the block adds
        assert full["average.y"][tick, 0] == direct
    sums = np.cumsum(np.concatenate([[0.0], history]))  # every window's sum, to rounding
    means = (sums[window:] - sums[:-window]) / window
    np.testing.assert_allclose(full["average.y"][:, 0], means, rtol=0, atol=1e-9)
    # a grid of 300 x 400: scipy's bilinear interpolation, clamped
    x = np.clip(u, data["rows"][0], data["rows"][-1])
    y = np.clip(full["slow.y"][:, 0], data["cols"][0], data["cols"][-1])
    reference = scipy.interpolate.RegularGridInterpolator(
        (data["rows"], data["cols"]), data["grid"]
    )
    np.testing.assert_allclose(full["map.y"][:, 0], reference(np.column_stack([x, y])), atol=1e-12)


def test_a_one_second_delay_at_1_khz_is_u_a_thousand_ticks_before(tmp_path):
    d = Diagram("a second")
    d.add("wave", Sine(35.0, 7.0, 0.3, 2.0, width=1))
    d.add("delay", TransportDelay(1_000, initial=0.25, dt=DT))
    d.connect("wave.y", "delay.u")
    d.record("wave.y", "delay.y")
    result = Simulator(d, base_step=DT, engine="python").run(1.3)
    u, y = result["wave.y"][:, 0], result["delay.y"][:, 0]
    assert np.array_equal(y[1_000:], u[:-1_000]) and np.all(y[:1_000] == 0.25)


def test_the_generated_code_does_not_grow_with_the_data(runs):
    folder = runs[0]

    def lines(sizes: dict) -> int:
        trace = trace_plan(Simulator(diagram(sizes, folder), base_step=DT).plan)
        return len(numba_source._sources(trace).text.splitlines())

    assert lines(FULL) == lines(SMALL)


def test_memory_grows_with_the_data_alone(runs):
    """Peak memory of the compiled run, full size over small: a small multiple of the data."""
    _folder, _full, full_report, small_report, _others = runs
    grown = (full_report["maxrss_kb"] - small_report["maxrss_kb"]) * 1024
    data = data_bytes(FULL) - data_bytes(SMALL)
    assert grown < 12 * data, (grown, data)
    # what Python and numpy allocated (numba's own arrays aside): likewise
    assert full_report["traced_peak"] - small_report["traced_peak"] < 12 * data
