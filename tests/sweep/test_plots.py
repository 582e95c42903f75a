"""The figures of a sweep: a heat map over two grid dimensions, a line over one, failures marked.

Drawn from Datasets of the store's shape, built here with known values, so the
tests need no run: which members count as failed, which axes are logarithmic,
and that every metric of a sweep gets its PNG.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from blocks.sweep.plots import SweepPlotError, _failed, _is_log, draw_sweep_plots, render_metric
from blocks.sweep.store import to_grid


def member_dataset(dimensions, values, errors=None):
    """A Dataset along ``member`` as SweepStore.dataset gives it, for a product grid."""
    names = [n for n, _ in dimensions]
    grids = np.meshgrid(*[v for _, v in dimensions], indexing="ij")
    n = grids[0].size
    coords = {"member": np.arange(n)}
    coords |= {name: ("member", g.ravel()) for name, g in zip(names, grids, strict=True)}
    data = {"F_max": ("member", np.asarray(values, dtype=float).ravel())}
    data["error"] = ("member", np.array(errors if errors is not None else [""] * n))
    data["done"] = ("member", np.ones(n, dtype=bool))
    attrs = {
        "dimensions": [[name, len(v)] for name, v in dimensions],
        "sampled": [],
        "metrics": {"F_max": "max(abs(arm.F[0]))"},
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def test_a_logspace_gets_a_log_axis_and_a_linspace_does_not():
    assert _is_log(np.logspace(2, 5, 7))
    assert not _is_log(np.linspace(0.5, 3.0, 6))
    assert not _is_log(np.array([1.0, 2.0]))  # two points say nothing of the spacing


def test_failed_members_are_errors_or_non_finite_metrics():
    ke, m2 = np.logspace(2, 5, 4), np.linspace(0.5, 3.0, 3)
    values = np.arange(12.0)
    values[5] = np.nan
    errors = [""] * 12
    errors[7] = "t = 3 s: block 'arm' ... not finite"
    grid = to_grid(member_dataset([("ke", ke), ("m2", m2)], values, errors))
    failed = _failed(grid, "F_max")
    assert failed.shape == (4, 3)
    assert sorted(np.flatnonzero(failed.ravel())) == [5, 7]


def test_every_metric_of_a_two_dimensional_sweep_is_a_heat_map(tmp_path):
    ke, m2 = np.logspace(2, 5, 4), np.linspace(0.5, 3.0, 3)
    ds = member_dataset([("ke", ke), ("m2", m2)], np.outer(np.log10(ke), m2))
    (path,) = draw_sweep_plots(ds, tmp_path)
    assert path.name == "F_max.png" and path.read_bytes().startswith(b"\x89PNG")


def test_one_dimension_is_a_line_and_samples_a_band():
    ds = member_dataset([("dt", np.array([0.25e-3, 0.5e-3, 1e-3, 2e-3]))], [1.0, 2.0, 3.0, 4.0])
    assert render_metric(to_grid(ds), "F_max").startswith(b"\x89PNG")
    grid = xr.Dataset(
        {"F_max": (("ke", "sample"), np.random.default_rng(1).normal(size=(5, 16)))},
        coords={"ke": np.logspace(2, 5, 5), "sample": np.arange(16)},
        attrs={"metrics": {"F_max": "max(abs(arm.F[0]))"}},
    )
    assert render_metric(grid, "F_max").startswith(b"\x89PNG")


def test_an_unknown_metric_is_named():
    ds = member_dataset([("ke", np.logspace(2, 5, 4))], np.ones(4))
    with pytest.raises(SweepPlotError, match="no metric 'xi'.*F_max"):
        render_metric(to_grid(ds), "xi")
