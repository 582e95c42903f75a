"""``blocks analyze`` on diagram files: tables, JSON, figures and exit codes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.analyze import main

from .test_linearize import KP, T, plant_coefficients

FIGURE1 = Path(__file__).resolve().parents[2] / "diagrams" / "figure1.yaml"

HAND_LOOP = """\
name: hand_loop
base_step: 0.01
duration: 1.0
parameters:
  tau_p: 0.05
  K: 2.0
  Kp: 2.0
blocks:
  r: {type: constant, value: 1.0}
  e: {type: sum, signs: "+-"}
  kp: {type: gain, K: Kp}
  delay: {type: unit_delay}
  plant:
    type: lti
    system: {tf: {num: [K], den: [tau_p, 1]}}
    dt: 0.01
connections:
  - r.y -> e.u1
  - plant.y -> e.u2
  - e.y -> kp.u
  - kp.y -> delay.u
  - delay.y -> plant.u
"""


@pytest.fixture
def hand_loop(tmp_path: Path) -> Path:
    path = tmp_path / "hand_loop.yaml"
    path.write_text(HAND_LOOP)
    return path


def test_lti_block_table_and_figures(hand_loop, tmp_path, capsys):
    out = tmp_path / "figs"
    assert main([str(hand_loop), "plant", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "LTI block 'plant'" in text and "-20" in text  # the pole -1/tau
    assert sorted(p.name for p in out.iterdir()) == [
        "analysis-plant-bode.png", "analysis-plant-pzmap.png", "analysis-plant-step.png",
    ]  # fmt: skip


def test_closed_loop_json(hand_loop, capsys):
    assert main([str(hand_loop), "--closed-loop", "--at", "0.3", "--json", "--no-plots"]) == 0
    data = json.loads(capsys.readouterr().out)
    poles = [complex(*p["pole"]) for p in data["closed_loop"]["poles"]]
    a, b = plant_coefficients(T)
    np.testing.assert_allclose(
        np.sort_complex(poles), np.sort_complex(np.roots([1, -a, KP * b])), atol=1e-9
    )
    assert data["closed_loop"]["unstable"] == 0


def test_set_makes_the_loop_unstable_and_marks_it(hand_loop, capsys):
    _, b = plant_coefficients(T)
    gain = 1.2 / b
    assert main([str(hand_loop), "--closed-loop", "--at", "0", "--set", f"Kp={gain}",
                 "--no-plots"]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert text.count("!!") == 3  # two poles and the legend line
    assert "2 pole(s) on or outside the unit circle" in text


def test_user_mistakes_exit_2_without_traceback(hand_loop, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([str(hand_loop), "nothere"]) == 2
    assert main([str(hand_loop), "kp", "--target", "kp.y=1"]) == 2  # kp itself linearizes
    assert main([str(tmp_path / "missing.yaml")]) == 2
    assert main([str(hand_loop), "--closed-loop"]) == 2
    assert main([str(hand_loop), "--closed-loop", "--at", "0.1", "--loop-at", "kp"]) == 2
    err = capsys.readouterr().err
    assert not (tmp_path / "hand_loop-analysis").exists()  # nothing written on a mistake
    assert "Traceback" not in err
    assert "no block called 'nothere'" in err and "--target needs --trim" in err


@pytest.mark.skipif(not FIGURE1.exists(), reason="diagrams/figure1.yaml not written yet")
def test_figure1_impedance_filter_double_pole_per_axis(capsys):
    assert main([str(FIGURE1), "impedance", "--json", "--no-plots"]) == 0
    data = json.loads(capsys.readouterr().out)
    (report,) = data["blocks"]
    poles = [complex(*p["pole"]) for p in report["written"]["poles"]]
    assert len(poles) == 4  # a double pole per axis
    assert all(abs(p + 5.0) < 1e-6 for p in poles)
    assert all(p["damping"] == pytest.approx(1.0) for p in report["written"]["poles"])
    assert all(
        p["abs_z"] == pytest.approx(math.exp(-5 * 0.001)) for p in report["simulated"]["poles"]
    )


def test_transfer_between_two_signals(hand_loop, tmp_path, capsys):
    a, b = plant_coefficients(T)
    out = tmp_path / "figs"
    args = [str(hand_loop), "--closed-loop", "--at", "0.3", "--transfer", "r.y", "plant.y"]
    assert main([*args, "--json", "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    (pair,) = data["transfer"].values()
    assert pair["dc_gain"] == pytest.approx(KP * b / (1 - a + KP * b), rel=1e-6)
    assert (out / "analysis-hand_loop-r-y-to-plant-y-t0.3.png").exists()
    assert main([str(hand_loop), "--transfer", "r.y", "plant.y"]) == 2
