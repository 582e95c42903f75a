"""The Python API of a run: Results as pandas and xarray, Results.plot, a Diagram's SVG.

Every check compares with facts found independently of the code under test:
the arrays of ``results[name]``, their shapes, the time base, the blocks the
diagram was built from.
"""

from __future__ import annotations

import io
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from blocks import Diagram, Members, Simulator
from blocks.engine.results import Results
from blocks.library import Constant, Gain, Sum, UnitDelay

try:
    import pandas as pd
except ImportError:  # pragma: no cover - the test extra installs it
    pd = None
try:
    import xarray as xr
except ImportError:  # pragma: no cover - the test extra installs it
    xr = None

needs_pandas = pytest.mark.skipif(pd is None, reason="pandas is not installed (pip install pandas)")
needs_xarray = pytest.mark.skipif(xr is None, reason="xarray is not installed (pip install xarray)")

DT = 0.01


def accumulator(gain: float | Members, start: list[float] | Members) -> Diagram:
    """x[k+1] = x[k] + gain * c: a width-2 ramp from ``start``, and a width-1 constant."""
    d = Diagram("ramp")
    d.add("c", Constant([1.0, -2.0]))
    d.add("k", Gain(gain, width=2))
    d.add("acc", Sum("++", width=2))
    d.add("z", UnitDelay(width=2, initial=start))
    d.add("one", Constant(3.0))
    d.connect("c.y", "k.u")
    d.connect("k.y", "acc.u1")
    d.connect("z.y", "acc.u2")
    d.connect("acc.y", "z.u")
    d.record("z.y", "one.y")
    return d


@pytest.fixture(scope="module")
def single() -> Results:
    return Simulator(accumulator(0.5, [0.0, 1.0]), base_step=DT).run(0.2)


@pytest.fixture(scope="module")
def members() -> Results:
    d = accumulator(Members([0.5, 2.0, -1.0]), Members([[0.0, 1.0], [1.0, 0.0], [2.0, 2.0]]))
    return Simulator(d, base_step=DT).run(0.2)


def test_the_runs_have_the_shapes_the_tests_rely_on(single, members):
    assert single["z.y"].shape == (21, 2) and single["one.y"].shape == (21, 1)
    assert members["z.y"].shape == (3, 21, 2) and members.members == 3
    # the ramp grows by gain * c each tick
    assert np.allclose(np.diff(single["z.y"][:, 0]), 0.5)


# -- pandas -----------------------------------------------------------------------------------


@needs_pandas
def test_to_pandas_of_a_single_run_is_indexed_by_t_with_one_column_per_component(single):
    df = single.to_pandas()
    assert list(df.columns) == ["z.y[0]", "z.y[1]", "one.y[0]"]
    assert df.index.name == "t"
    assert np.array_equal(df.index.to_numpy(), single.t)
    assert df.shape == (21, 3)
    for name, width in (("z.y", 2), ("one.y", 1)):
        for i in range(width):
            assert np.array_equal(df[f"{name}[{i}]"].to_numpy(), single[name][:, i])


@needs_pandas
def test_to_pandas_of_a_members_run_has_a_member_level(members):
    df = members.to_pandas()
    assert df.index.names == ["member", "t"]
    assert df.shape == (3 * 21, 3)
    for m in range(3):
        alone = df.xs(m, level="member")
        assert np.array_equal(alone.index.to_numpy(), members.t)
        for i in range(2):
            assert np.array_equal(alone[f"z.y[{i}]"].to_numpy(), members["z.y"][m, :, i])
        assert np.array_equal(alone["one.y[0]"].to_numpy(), members["one.y"][m, :, 0])
    mean = df.groupby(level="t").mean()
    assert np.allclose(mean["z.y[1]"].to_numpy(), members["z.y"][:, :, 1].mean(axis=0))


@needs_pandas
def test_to_pandas_leaves_out_a_signal_on_another_time_base_with_a_warning(single):
    slow = Results(
        t=single.t,
        signals=dict(single.signals) | {"slow.y": np.ones((3, 1))},
        times=dict(single.times) | {"slow.y": np.array([0.0, 0.1, 0.2])},
    )
    with pytest.warns(UserWarning, match="slow.y"):
        df = slow.to_pandas()
    assert "slow.y[0]" not in df.columns and df.shape == (21, 3)


def test_a_missing_optional_package_is_named_with_how_to_install_it(single, monkeypatch):
    for module in ("pandas", "xarray"):
        monkeypatch.setitem(sys.modules, module, None)  # import of it now raises ImportError
    with pytest.raises(ImportError, match=r"pip install pandas.*blocks\[data\]"):
        single.to_pandas()
    with pytest.raises(ImportError, match=r"pip install xarray.*blocks\[data\]"):
        single.to_xarray()


# -- xarray -----------------------------------------------------------------------------------


@needs_xarray
def test_to_xarray_of_a_single_run(single):
    ds = single.to_xarray()
    assert set(ds.data_vars) == {"z.y", "one.y"}
    assert ds["z.y"].dims == ("t", "z.y_dim") and ds["one.y"].dims == ("t", "one.y_dim")
    assert np.array_equal(ds["z.y"].to_numpy(), single["z.y"])
    assert np.array_equal(ds["one.y"].to_numpy(), single["one.y"])
    assert np.array_equal(ds["t"].to_numpy(), single.t)
    assert ds["t"].attrs["units"] == "s"
    assert ds.attrs["diagram"] == "ramp"
    assert ds.attrs["engine"] == single.metadata["engine"]
    assert ds.attrs["status"] == "completed"
    assert "versions" not in ds.attrs and "error" not in ds.attrs  # nested, null


@needs_xarray
def test_to_xarray_of_a_members_run(members):
    ds = members.to_xarray()
    assert ds["z.y"].dims == ("member", "t", "z.y_dim")
    assert np.array_equal(ds["member"].to_numpy(), [0, 1, 2])
    assert np.array_equal(ds["z.y"].to_numpy(), members["z.y"])
    assert np.array_equal(ds["z.y"].sel(member=1).to_numpy(), members["z.y"][1])
    assert ds.attrs["members"] == 3


@needs_xarray
def test_to_xarray_keeps_a_signal_on_another_time_base_on_its_own_time(single):
    slow_t = np.array([0.0, 0.1, 0.2])
    slow = Results(
        t=single.t,
        signals=dict(single.signals) | {"slow.y": np.arange(3.0).reshape(3, 1)},
        times=dict(single.times) | {"slow.y": slow_t},
    )
    ds = slow.to_xarray()
    assert ds["slow.y"].dims == ("t@slow.y", "slow.y_dim")
    assert np.array_equal(ds["t@slow.y"].to_numpy(), slow_t)
    assert ds["t@slow.y"].attrs["units"] == "s"
    assert np.array_equal(ds["slow.y"].to_numpy(), slow["slow.y"])


# -- plot -------------------------------------------------------------------------------------


def _lines(ax) -> list[tuple[str, np.ndarray, np.ndarray]]:
    return [(line.get_label(), line.get_xdata(), line.get_ydata()) for line in ax.get_lines()]


def test_plot_draws_one_line_per_component_with_the_recorded_data(single):
    from matplotlib.figure import Figure

    figure = single.plot("z.y", units={"z.y": "m"})
    assert isinstance(figure, Figure)
    (ax,) = figure.axes
    lines = _lines(ax)
    assert [label for label, _, _ in lines] == ["z.y[0]", "z.y[1]"]
    for i, (_, x, y) in enumerate(lines):
        assert np.array_equal(x, single.t)
        assert np.array_equal(y, single["z.y"][:, i])
    assert ax.get_xlabel() == "time (s)"
    assert ax.get_ylabel() == "z.y (m)"
    figure.savefig(io.BytesIO(), format="png")  # headless: drawable


def test_plot_with_no_names_draws_every_signal_onto_a_given_axes(single):
    from matplotlib.figure import Figure

    ax = Figure().subplots()
    assert single.plot(ax=ax) is ax
    labels = [label for label, _, _ in _lines(ax)]
    assert labels == ["z.y[0]", "z.y[1]", "one.y"]
    assert np.array_equal(ax.get_lines()[2].get_ydata(), single["one.y"][:, 0])


def test_plot_of_a_members_run_draws_each_member(members):
    (ax,) = members.plot("one.y").axes
    lines = _lines(ax)
    assert len(lines) == 3
    for m, (_, x, y) in enumerate(lines):
        assert np.array_equal(x, members.t)
        assert np.array_equal(y, members["one.y"][m, :, 0])


def test_plot_names_an_unrecorded_signal_and_marks_a_failed_run(single):
    from blocks.plotting import PlotError

    with pytest.raises(PlotError, match="nope.y"):
        single.plot("nope.y")
    failed = Results(t=single.t, signals=single.signals, times=single.times, status="failed")
    assert "failed" in failed.plot("z.y").axes[0].get_title()


def test_plot_asks_for_names_when_too_many_signals_are_recorded(single):
    many = {f"b{i}.y": single["one.y"] for i in range(20)}
    crowded = Results(t=single.t, signals=many, times=dict.fromkeys(many, single.t))
    with pytest.raises(ValueError, match="name the ones to plot"):
        crowded.plot()


# -- the diagram's SVG ------------------------------------------------------------------------


def test_a_diagram_shows_itself_as_svg_naming_every_block():
    d = accumulator(0.5, [0.0, 1.0])
    svg = d._repr_svg_()
    root = ET.fromstring(svg)
    assert root.tag.endswith("svg")
    texts = {e.text.strip() for e in root.iter() if e.tag.endswith("text") and e.text}
    assert {"c", "k", "acc", "z", "one"} <= texts  # every block the test added, by name
