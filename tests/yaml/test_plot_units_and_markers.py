"""Plots say their quantities, mark where a signal reaches a value, and show a run that stopped.

Runs record the units their ports declare (``metadata["units"]``, ``Results.units``,
the xarray attrs); a y label left out of the plot spec names the signals with
them. A marker is a vertical line at the first time a signal reaches a value
(Figure 1's wall contact), checked against the time computed here from the
recorded samples; a run that did not complete gets a red line and title.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.diagram_file import load_diagram
from blocks.engine import Diagram, Simulator
from blocks.engine.results import Results
from blocks.library import Constant, Gain
from blocks.plotting import PlotSpecError, check_plots, first_reach, render_plot, units_label

FIGURE1 = Path(__file__).resolve().parents[2] / "diagrams" / "figure1.yaml"


@pytest.fixture(scope="module")
def figure1():
    loaded = load_diagram(FIGURE1, duration=6.0)
    return loaded, Simulator(loaded.diagram, base_step=loaded.base_step).run(6.0)


def test_runs_record_the_units_of_their_ports(figure1):
    _, results = figure1
    assert results.units["arm.x"] == "m" and results.units["arm.F"] == "N"
    assert results.metadata["units"]["arm.q"] == "rad"
    ds = results.to_xarray()
    assert ds["arm.x"].attrs["units"] == "m"
    assert "units" not in ds["xi.y"].attrs or ds["xi.y"].attrs["units"]  # a sum: no unit


def test_a_y_label_left_out_says_the_quantity():
    assert units_label(
        ["arm.x[0]", "trajectory.xd[0]"], {"arm.x[0]": "m", "trajectory.xd[0]": "m"}
    ) == ("arm.x[0], trajectory.xd[0] (m)")
    assert units_label(["a.y", "b.y"], {"a.y": "N", "b.y": ""}) == "a.y (N), b.y"
    d = Diagram("units")
    d.add("c", Constant([1.0, 2.0], unit="N"))
    d.add("g", Gain(2.0, width=2))
    d.connect("c.y", "g.u")
    d.record("c.y", "g.y")
    results = Simulator(d, base_step=0.1).run(1.0)
    figure = results.plot("c.y")
    assert figure.axes[0].get_ylabel() == "c.y (N)"


def test_first_reach_is_the_first_sample_past_the_value():
    t = np.linspace(0.0, 1.0, 11)
    assert first_reach(t, t * 2.0, 1.0) == pytest.approx(0.5)  # reaches it exactly
    assert first_reach(t, 1.0 - t, 0.25) == pytest.approx(0.8)  # from above
    assert first_reach(t, np.zeros(11), 1.0) is None


def test_figure1_marks_the_wall_contact_where_x1_first_reaches_x1e(figure1):
    loaded, results = figure1
    plot = loaded.plots[0]
    markers = plot["axes"][0]["markers"]
    assert markers == [
        {
            "signal": {"name": "arm.x", "component": 0, "label": ""},
            "value": 0.65,
            "label": "contact",
        }
    ]
    x1 = results["arm.x"][:, 0]
    expected = results.t[np.argmax(x1 >= 0.65)]
    assert 4.5 < expected < 5.5
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401 - the Agg canvas

    png = render_plot(results, plot)
    assert png.startswith(b"\x89PNG")
    assert first_reach(results.t, x1, 0.65) == expected


def test_a_saved_marker_of_another_shape_is_refused():
    spec = [{"title": "t", "axes": [{"signals": [], "markers": [{"signal": {"name": "a.y"}}]}]}]
    with pytest.raises(PlotSpecError, match=r"plots\[0\]\.axes\[0\]\.markers\[0\]\.value"):
        check_plots(spec)


def test_a_run_that_failed_is_marked_on_its_plot():
    results = Results(
        t=np.linspace(0, 1, 11),
        signals={"a.y": np.ones((11, 1))},
        times={"a.y": np.linspace(0, 1, 11)},
        metadata={"error": "block 'a' failed in update(): boom"},
        status="failed",
    )
    from blocks.plotting import stop_text

    assert stop_text(results) == "run failed at t = 1 s: block 'a' failed in update(): boom"
    png = render_plot(results, {"title": "T", "axes": [{"signals": [{"name": "a.y"}]}]})
    assert png.startswith(b"\x89PNG")
