"""The two studies of docs/theory.md, as shipped: tuning Figure 1's inner loop (figure1_tune.yaml)
and fitting the wall to a noisy measured force (figure1_fit.yaml)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram
from blocks.engine.simulator import Simulator
from blocks.sweep.metrics import evaluate_metric, parse_metric

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"


@pytest.mark.slow
def test_tuning_lowers_the_impedance_error_within_the_force_bound(tmp_path, capsys):
    diagram = tmp_path / "figure1_tune.yaml"
    shutil.copy(DIAGRAMS / "figure1_tune.yaml", diagram)
    code = main(["tune", str(diagram), "--out", str(tmp_path / "tune"), "--engine", "compiled"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert err.count("blocks tune: iteration") >= 3
    assert "the cost went from" in out
    report = json.loads((tmp_path / "tune" / "report.json").read_text())
    assert report["improved"]
    assert report["cost"]["tuned"] < 0.7 * report["cost"]["start"]  # 0.0202 -> 0.0130 m
    assert report["runs"] <= 40
    # the tuned file, run on its own, has that cost and keeps the force within its bound
    tuned = load_diagram(tmp_path / "figure1_tune.tuned.yaml")
    for name in ("Kp", "Kv", "Gamma"):
        assert tuned.parameters[name] == pytest.approx(report["parameters"][name]["tuned"])
    run = Simulator(tuned.diagram, base_step=tuned.base_step).run(tuned.duration)

    def metric(text: str) -> float:
        return evaluate_metric(parse_metric(text), run.signals, run.t, {}, 1)[0]

    assert metric("sqrt(mean(xi.y[0]**2 + xi.y[1]**2))") == pytest.approx(
        report["cost"]["tuned"], rel=1e-6
    )
    assert metric("max(abs(arm.F[0]))") <= 3.65 * (1 + 1e-6)
    text = (tmp_path / "figure1_tune.tuned.yaml").read_text()
    assert "# 1/s^2" in text and "# adaptation gain" in text  # comments kept
    assert (tmp_path / "tune" / "before_after.png").stat().st_size > 0


@pytest.mark.slow
def test_the_fit_recovers_the_wall_within_its_confidence_interval(tmp_path, capsys):
    diagram = tmp_path / "figure1_fit.yaml"
    shutil.copy(DIAGRAMS / "figure1_fit.yaml", diagram)
    measured = tmp_path / "measured"
    assert main(["run", str(diagram), "--out", str(measured), "--no-plots"]) == 0
    code = main(
        [
            "fit",
            str(diagram),
            "--data",
            str(measured / "results.csv"),
            "--out",
            str(tmp_path / "fit"),
            "--engine",
            "compiled",
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    report = json.loads((tmp_path / "fit" / "report.json").read_text())
    for name, truth, start in (("ke", 3000.0, 1000.0), ("be", 25.0, 10.0)):
        entry = report["parameters"][name]
        assert entry["start"] == start
        low, high = entry["interval"]
        assert low < truth < high, (name, entry)
        assert entry["standard_error"] < 0.02 * truth
    fitted = load_diagram(tmp_path / "figure1_fit.fitted.yaml")
    assert fitted.parameters["ke"] == pytest.approx(report["parameters"]["ke"]["fitted"])
    assert np.isfinite(report["sigma"]) and report["residuals"] == 10001
    assert "ke = " in out and "95 % interval" in out
