"""Sampled matrices kept in the compile cache: read back as the same bits, damage recomputed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from blocks.library import ImpedanceFilter
from blocks.library import sampling_cache as sc
from blocks.library.sampling import sample

A = np.array([[0.0, 1.0], [-25.0, -10.0]])
B = np.array([[0.0], [1.0]])
C = np.array([[1.0, 0.0], [0.0, 1.0], [-25.0, -10.0]])
D = np.array([[0.0], [0.0], [1.0]])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache folder of the test's own, and a count of the matrices computed."""
    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    monkeypatch.setenv("BLOCKS_CACHE_DIR", str(folder))
    computed = []

    def counted(*args):
        computed.append(args)
        return sample(*args)

    monkeypatch.setattr(sc, "sample", counted)
    return folder, computed


def entry(folder):
    (path,) = folder.glob("sampled_*.json")
    return path


@pytest.mark.parametrize("method", ["zoh", "foh", "tustin"])
def test_a_second_sampling_reads_the_same_bits_from_the_cache(cache, method):
    folder, computed = cache
    first = sc.sampled(A, B, C, D, 1e-3, method)
    second = sc.sampled(A, B, C, D, 1e-3, method)
    assert len(computed) == 1
    for kept, ref in zip(second, sample(A, B, C, D, 1e-3, method), strict=True):
        assert kept.shape == ref.shape and np.array_equal(kept, ref)
    for a, b in zip(first, second, strict=True):
        assert np.array_equal(a, b)
    assert entry(folder).stat().st_mode & 0o077 == 0


def test_another_period_method_or_matrix_is_another_entry(cache):
    folder, computed = cache
    sc.sampled(A, B, C, D, 1e-3, "zoh")
    sc.sampled(A, B, C, D, 2e-3, "zoh")
    sc.sampled(A, B, C, D, 1e-3, "foh")
    sc.sampled(A * 1.0000001, B, C, D, 1e-3, "zoh")
    assert len(computed) == 4
    assert len(list(folder.glob("sampled_*.json"))) == 4


@pytest.mark.parametrize(
    "damage",
    [
        lambda text: text[: len(text) // 2],  # truncated
        lambda text: text.replace("0x1", "0x3", 1),  # a number changed: the digest fails
        lambda text: json.dumps({"matrices": [[["0x1p+0"]]] * 4, "sha256": "0"}),
        lambda text: "not json",
        lambda text: json.dumps([1, 2, 3]),
    ],
)
def test_a_damaged_entry_is_computed_again_and_rewritten(cache, damage):
    folder, computed = cache
    sc.sampled(A, B, C, D, 1e-3)
    path = entry(folder)
    path.write_text(damage(path.read_text()))
    again = sc.sampled(A, B, C, D, 1e-3)
    assert len(computed) == 2
    for a, b in zip(again, sample(A, B, C, D, 1e-3), strict=True):
        assert np.array_equal(a, b)
    sc.sampled(A, B, C, D, 1e-3)
    assert len(computed) == 2  # the rewritten entry is read


def test_a_well_formed_entry_of_other_shapes_is_not_used(cache):
    folder, computed = cache
    sc.sampled(A, B, C, D, 1e-3)
    path = entry(folder)
    numbers = [[["0x1p+0"]]] * 4
    path.write_text(json.dumps({"matrices": numbers, "sha256": sc._numbers_digest(numbers)}))
    Ad, _, _, _ = sc.sampled(A, B, C, D, 1e-3)
    assert Ad.shape == (2, 2) and len(computed) == 2


def test_a_folder_others_can_write_is_not_read_nor_written(cache):
    folder, computed = cache
    sc.sampled(A, B, C, D, 1e-3)
    folder.chmod(0o777)
    try:
        sc.sampled(A, B, C, D, 1e-3)
        assert len(computed) == 2  # what is there is not used
        entry(folder).unlink()
        sc.sampled(A, B, C, D, 1e-3)
        assert not list(folder.glob("sampled_*.json"))
    finally:
        folder.chmod(0o700)


def test_an_entry_others_can_write_is_not_read(cache):
    folder, computed = cache
    sc.sampled(A, B, C, D, 1e-3)
    entry(folder).chmod(0o666)
    sc.sampled(A, B, C, D, 1e-3)
    assert len(computed) == 2


def test_a_filter_built_twice_samples_once(cache):
    _, computed = cache
    first = ImpedanceFilter(M=1.0, B=10.0, K=25.0, dt=1e-3).matrices
    second = ImpedanceFilter(M=1.0, B=10.0, K=25.0, dt=1e-3).matrices
    assert len(computed) == 1
    for a, b in zip(first, second, strict=True):
        assert np.array_equal(a, b)
