"""noise: the generator against integer arithmetic, the engines' bits, members, statistics.

The recurrence is checked against a pure-integer Python implementation of L'Ecuyer's
combined generator and Box–Muller; the samples' mean, variance, lag-1 autocorrelation and
distribution (Kolmogorov–Smirnov) against the normal law; interpreted, generated Python
and numba-compiled runs give the same bits; a members run equals its single runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from blocks import Diagram, Members, Simulator
from blocks.errors import ParameterError
from blocks.library import Noise
from blocks.library.noise import seed_state

# L'Ecuyer (1988), written out again here in Python ints.
M1, A1, M2, A2 = 2147483563, 40014, 2147483399, 40692


def integer_stream(x1: int, x2: int, samples: int) -> tuple[list[tuple[int, int]], list[float]]:
    """States after every sample and the standard normal samples, by integer arithmetic."""
    states, normals = [], []
    for _ in range(samples):
        draws = []
        for _ in range(2):
            z = (x1 - x2) % (M1 - 1)
            draws.append((z if z else M1 - 1) / M1)
            x1, x2 = A1 * x1 % M1, A2 * x2 % M2
        normals.append(math.sqrt(-2.0 * math.log(draws[0])) * math.cos(2.0 * math.pi * draws[1]))
        states.append((x1, x2))
    return states, normals


def noise_run(block: Noise, duration: float, engine: str = "interpreted", base_step=None):
    d = Diagram("noise")
    d.add("n", block)
    d.record("n.y")
    return Simulator(d, base_step=base_step or block.dt, engine=engine).run(duration)


def test_recurrence_equals_integer_arithmetic_for_1000_steps():
    block = Noise(mean=0.0, variance=1.0, seed=7)
    state = block.initial_state()
    x1, x2 = seed_state(7, 0)
    assert state == (float(x1), float(x2))
    states, normals = integer_stream(x1, x2, 1000)
    for k in range(1000):
        (y,) = block.output(0.0, state, ())
        assert y[0] == normals[k]
        state = block.update(0.0, state, ())
        assert state == (float(states[k][0]), float(states[k][1]))


def test_mean_and_variance_scale_the_normal_samples():
    x1, x2 = seed_state(3, 0)
    _, normals = integer_stream(x1, x2, 50)
    r = noise_run(Noise(mean=2.0, variance=0.25, dt=0.1, seed=3), 4.9)
    np.testing.assert_allclose(r["n.y"][:, 0], 2.0 + 0.5 * np.array(normals), rtol=0, atol=1e-15)


def test_power_is_variance_times_dt():
    a = noise_run(Noise(power=0.02, dt=0.01, seed=5), 1.0)["n.y"]
    b = noise_run(Noise(variance=2.0, dt=0.01, seed=5), 1.0)["n.y"]
    np.testing.assert_allclose(a, b, rtol=1e-15)


def test_statistics_of_20000_samples():
    n, mean, var = 20000, 1.5, 4.0
    y = noise_run(Noise(mean=mean, variance=var, dt=0.01, seed=2024), (n - 1) * 0.01, "python")
    y = y["n.y"][:, 0]
    assert y.size == n
    # mean: sd sqrt(var/n); sample variance of normals: sd var·sqrt(2/(n-1)).
    assert abs(y.mean() - mean) < 4 * math.sqrt(var / n)
    assert abs(y.var(ddof=1) - var) < 4 * var * math.sqrt(2 / (n - 1))
    e = y - y.mean()
    r1 = np.dot(e[:-1], e[1:]) / np.dot(e, e)
    assert abs(r1) < 4 / math.sqrt(n)
    p = stats.kstest((y - mean) / math.sqrt(var), "norm").pvalue
    assert p > 1e-3


def test_seeds_and_components_give_different_streams():
    y = noise_run(Noise(width=3, seed=1), 1.0)["n.y"]
    other = noise_run(Noise(width=3, seed=2), 1.0)["n.y"]
    columns = [y[:, 0], y[:, 1], y[:, 2], other[:, 0], other[:, 1], other[:, 2]]
    for i in range(len(columns)):
        for j in range(i):
            assert abs(np.corrcoef(columns[i], columns[j])[0, 1]) < 0.4
            assert not np.any(columns[i] == columns[j])


def test_held_between_samples_when_the_base_step_is_finer():
    fine = noise_run(Noise(dt=0.01, seed=9), 0.5, base_step=0.001)
    coarse = noise_run(Noise(dt=0.01, seed=9), 0.5)
    y = fine["n.y"][:500, 0].reshape(50, 10)
    assert np.all(y == y[:, :1])
    np.testing.assert_array_equal(y[:, 0], coarse["n.y"][:50, 0])


def test_members_equal_single_runs():
    block = Noise(mean=Members([0.0, -1.0]), variance=Members([1.0, 9.0]), seed=Members([4, 11]))
    both = noise_run(block, 1.0)["n.y"]
    for i, (m, v, s) in enumerate(((0.0, 1.0, 4), (-1.0, 9.0, 11))):
        single = noise_run(Noise(mean=m, variance=v, seed=s), 1.0)["n.y"]
        np.testing.assert_array_equal(both[i], single)
    python = noise_run(block, 1.0, "python")["n.y"]
    np.testing.assert_array_equal(python, both)


def test_every_engine_gives_the_same_bits():
    def make():
        return Noise(mean=[0.0, 3.0], power=[1e-3, 4e-3], dt=0.002, seed=123, width=2)

    runs = {
        e: noise_run(make(), 0.4, e, base_step=0.001)["n.y"]
        for e in ("interpreted", "python", "compiled")
    }
    assert np.all(np.isfinite(runs["interpreted"]))
    np.testing.assert_array_equal(runs["python"], runs["interpreted"])
    np.testing.assert_array_equal(runs["compiled"], runs["interpreted"])


def test_registered_with_aliases():
    from blocks.diagram_file.build_blocks import ALIASES
    from blocks.library import block_class

    assert block_class("noise") is Noise
    assert ALIASES["band_limited_white_noise"] == "noise"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"variance": 1.0, "power": 1.0}, "noise: give variance or power"),
        ({"variance": -1.0}, "noise: variance must be finite and non-negative"),
        ({"power": math.inf}, "noise: power must be finite and non-negative"),
        ({"mean": math.inf}, "noise: mean must be finite"),
        ({"seed": 1.5}, "noise: seed must be an integer"),
        ({"seed": "x"}, "noise: seed must be an integer"),
        ({"dt": 0.0}, "noise: dt must be a positive"),
        ({"width": 0}, "noise: width must be a positive integer"),
        ({"mean": [1.0, 2.0], "width": 3}, "noise: mean"),
        ({"seed": Members([1, 2]), "mean": Members([0.0, 1.0, 2.0])}, "number of members"),
    ],
)
def test_bad_parameters(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        Noise(**kwargs).members  # noqa: B018


NOISE_FILE = """\
base_step: 0.001
duration: 0.1
blocks:
  n: {type: noise, mean: 1.0, power: 0.0002, dt: 0.002, seed: 8, width: 2}
record: [n.y]
"""


def test_a_diagram_file_names_noise_and_the_aliases_point_to_it():
    from blocks.diagram_file import DiagramFileError, load_text

    loaded = load_text(NOISE_FILE, "noise.yaml")
    got = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)["n.y"]
    block = Noise(mean=1.0, power=0.0002, dt=0.002, seed=8, width=2)
    expected = noise_run(block, 0.1, base_step=0.001)["n.y"]
    np.testing.assert_array_equal(got, expected)
    with pytest.raises(DiagramFileError, match="the block type that does it is 'noise'"):
        load_text(NOISE_FILE.replace("type: noise", "type: white_noise"), "noise.yaml")
