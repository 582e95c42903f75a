"""A sweep's metrics from the command line (``--metric NAME=EXPR``), the default metrics of a
sweep that names none, and the metric names the results keep for themselves."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.cli.sweep import resume_command
from blocks.diagram_file import DiagramFileError, load_text
from blocks.sweep.metrics import default_metrics
from blocks.sweep.plan import plan_sweep
from blocks.sweep.spec import RESERVED

from .helpers import lag, single_run_metrics

#: A lag without a sweep section; its plots draw state.y, it records limit.y too.
LAG = lag(0.01, 0.5, "record: [limit.y]\nplots:\n  - title: the state\n    signals: [state.y]\n")
SWEPT = "k={linspace: [1, 20, 4]}"


@pytest.fixture(name="lag")
def lag_file(tmp_path):
    path = tmp_path / "lag.yaml"
    path.write_text(LAG)
    return path


def mistakes(path, **options) -> list[str]:
    with pytest.raises(DiagramFileError) as caught:
        plan_sweep(path, sets=[SWEPT], **options)
    return [str(e) for e in caught.value.errors]


def test_a_metric_from_the_command_line_is_checked_as_the_files_and_located(lag):
    found = mistakes(lag, metrics=["wide=final(state.y[0])", "no expression"])
    assert found == ["--metric no expression: write NAME=EXPR, e.g. F_max='max(abs(arm.F[0]))'"]
    found = mistakes(
        lag,
        metrics=[
            "wide=final(state.y[3])",
            "nowhere=max(nothere.y)",
            "undefined=final(state.y) * kk",
            "unreduced=state.y[0] + 1",
            "broken=max(state.y",
            "2fast=final(state.y)",
        ],
    )
    assert found[0] == (
        "--metric wide=final(state.y[3]): metric 'wide': state.y has width 1: component [3] "
        "does not exist (components are 0 to 0)"
    )
    assert found[1] == (
        "--metric nowhere=max(nothere.y): metric 'nowhere': no block called 'nothere' "
        "(in nothere.y)"
    )
    assert found[2].startswith(
        "--metric undefined=final(state.y) * kk: metric 'undefined': undefined name 'kk'; "
        "did you mean k?"
    )
    assert found[3].startswith(
        "--metric unreduced=state.y[0] + 1: metric 'unreduced': signal state.y[0] changes over "
        "the run"
    )
    assert found[4].startswith("--metric broken=max(state.y: metric 'broken': invalid expression")
    assert found[5].startswith("--metric 2fast=final(state.y): metric '2fast': a metric's name")
    assert len(found) == 6


@pytest.mark.parametrize("name", ["done", "error", "member", "t", "sample"])
def test_a_metric_named_as_the_results_own_variables_is_refused(lag, name):
    said = (
        f"metric {name!r}: the results name their own {RESERVED[name]} {name!r}: give the "
        "metric another name"
    )
    assert mistakes(lag, metrics=[f"{name}=final(state.y)"]) == [
        f"--metric {name}=final(state.y): {said}"
    ]
    text = LAG + f"sweep:\n  parameters: {{k: [1, 2]}}\n  metrics: {{{name}: final(state.y)}}\n"
    with pytest.raises(DiagramFileError) as caught:
        load_text(text, "lag.yaml")
    line = LAG.count("\n") + 3  # at the name: "  metrics: {" is 12 characters
    assert [str(e) for e in caught.value.errors] == [f"lag.yaml:{line}:13: {said}"]


def test_a_metric_named_as_a_dimension_of_the_command_line_is_refused(lag):
    found = mistakes(lag, metrics=["k=final(state.y)"])
    assert found == [
        f"--set {SWEPT}: metric 'k' has the name of a swept parameter: give it another"
    ]


def test_command_line_metrics_add_to_and_replace_the_files(tmp_path):
    path = tmp_path / "lag.yaml"
    path.write_text(LAG + "sweep:\n  metrics: {last: final(state.y), peak: max(limit.y)}\n")
    plan = plan_sweep(path, sets=[SWEPT], metrics=["peak=max(abs(limit.y))", "low=min(state.y)"])
    assert plan.spec.metrics == (
        ("last", "final(state.y)"),
        ("peak", "max(abs(limit.y))"),
        ("low", "min(state.y)"),
    )
    assert not plan.default_metrics
    again = plan_sweep(path, sets=[SWEPT], metrics={"low": "min(state.y)"})
    assert again.fingerprint != plan.fingerprint  # the metrics are part of the sweep


def test_a_sweep_that_names_no_metric_measures_the_plotted_signals(lag):
    plan = plan_sweep(lag, sets=[SWEPT])
    assert plan.default_metrics
    assert plan.spec.metrics == (
        ("final_state_y", "final(state.y[0])"),
        ("max_abs_state_y", "max(abs(state.y[0]))"),
    )
    unplotted = lag.with_name("unplotted.yaml")
    unplotted.write_text(LAG.split("plots:")[0])
    assert [m for m, _ in plan_sweep(unplotted, sets=[SWEPT]).spec.metrics] == [
        "final_limit_y",
        "max_abs_limit_y",
    ]
    nothing = lag.with_name("nothing.yaml")
    nothing.write_text(LAG.split("record:")[0])
    (found,) = mistakes(nothing)
    assert found == (
        f"{nothing}: the sweep computes nothing: give --metric NAME=EXPR, or in the file sweep: "
        "metrics: (one number per member) or keep: (signals kept in full) (and the file "
        "records no signal to measure by default)"
    )


def test_default_metric_names_follow_their_expressions_and_stay_apart():
    assert default_metrics([("arm.x", 1, 2), ("xi.y", 0, 1), ("arm.x", 1, 2)]) == (
        ("final_arm_x_1", "final(arm.x[1])"),
        ("max_abs_arm_x_1", "max(abs(arm.x[1]))"),
        ("final_xi_y", "final(xi.y[0])"),
        ("max_abs_xi_y", "max(abs(xi.y[0]))"),
    )
    names = [n for n, _ in default_metrics([("a_b.c", 0, 1), ("a.b_c", 0, 1)])]
    assert names == ["final_a_b_c", "max_abs_a_b_c", "final_a_b_c_", "max_abs_a_b_c_"]


def test_the_docs_ad_hoc_sweep_plans():
    """docs/sweeps.md's command: figure1.yaml has no sweep section and no flag adds a metric."""
    plan = plan_sweep("diagrams/figure1.yaml", sets=["ke={logspace: [2, 5, 16]}"])
    assert plan.members == 16 and plan.default_metrics
    assert ("max_abs_arm_F_0", "max(abs(arm.F[0]))") in plan.spec.metrics


def test_the_resume_command_repeats_the_metrics():
    args = argparse.Namespace(
        diagram="lag.yaml",
        set=[SWEPT],
        metric=["peak=max(abs(limit.y))"],
        chunk=None,
        duration=None,
        scheduler=None,
        workers=None,
        engine="auto",
        out="o",
    )
    assert resume_command(args) == (
        f"blocks sweep lag.yaml --set '{SWEPT}' --metric 'peak=max(abs(limit.y))' --out o --resume"
    )


@pytest.mark.slow
def test_an_ad_hoc_sweep_with_the_default_metrics_runs_and_equals_single_runs(
    capsys, tmp_path, lag
):
    from blocks.sweep.store import SweepStore

    out = tmp_path / "o"
    argv = ["sweep", str(lag), "--set", SWEPT, "--workers", "1", "--engine", "interpreted"]
    code = main([*argv, "--metric", "low=min(limit.y)", "--out", str(out), "--no-plots"])
    assert code == 0
    code = main([*argv, "--out", str(tmp_path / "defaults")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "note: no metric given" in captured.err and "final_state_y" in captured.err
    ds = SweepStore.open(tmp_path / "defaults").dataset()
    assert ds["done"].values.all()
    for i, k in enumerate(np.linspace(1, 20, 4)):
        metrics, _ = single_run_metrics(lag, {"k": k}, dict(default_metrics([("state.y", 0, 1)])))
        for name, value in metrics.items():
            assert ds[name].values[i] == pytest.approx(value, rel=1e-12, abs=1e-12), (name, k)
    assert sorted(p.name for p in (tmp_path / "defaults" / "plots").iterdir()) == [
        "final_state_y.png",
        "max_abs_state_y.png",
    ]
    assert list(SweepStore.open(out).dataset()["low"].values) == pytest.approx(
        [single_run_metrics(lag, {"k": k}, {"low": "min(limit.y)"})[0]["low"] for k in
         np.linspace(1, 20, 4)]
    )  # fmt: skip
