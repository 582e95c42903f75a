"""``blocks analyze --closed-loop`` on continuous and hybrid diagrams: which analysis, and why.

The diagrams are built in Python (tests/engine/continuous_blocks.py) and handed
to the command in place of a file's, so that the test reads the command's
choices and wording, not a block library's YAML.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import control
import numpy as np
import pytest

from blocks.cli import analyze
from blocks.library import FunctionBlock

from .test_cli import HAND_LOOP
from .test_continuous_loop import KP, PLANT, W, p_loop
from .test_hybrid_loop import CASES, hybrid, plant


@pytest.fixture
def diagram_file(tmp_path: Path, monkeypatch):
    """Make ``blocks analyze`` load the given diagram for a (dummy) file path."""
    path = tmp_path / "given.yaml"
    path.write_text("name: given\n")

    def use(diagram, base_step: float, solver=None) -> str:
        loaded = SimpleNamespace(diagram=diagram, base_step=base_step, solver=solver)
        monkeypatch.setattr(analyze, "_load", lambda *a, **k: loaded)
        return str(path)

    return use


def run_json(capsys, *argv: str) -> dict:
    assert analyze.main([*argv, "--json", "--no-plots"]) == 0
    return json.loads(capsys.readouterr().out)


def test_a_continuous_diagram_gets_its_exact_continuous_loop(diagram_file, capsys):
    path = diagram_file(p_loop(), 0.01)
    assert analyze.main([path, "--closed-loop", "--at", "1.3", "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "Closed-loop poles of the continuous loop at t = 1.3 s" in text
    assert "A = df/dy: the exact Jacobian of the traced right-hand side" in text
    assert "all poles in the left half plane" in text
    data = run_json(capsys, path, "--closed-loop", "--at", "1.3")
    loop = data["closed_loop"]
    assert loop["kind"] == "continuous" and loop["method"] == "exact" and loop["dt"] == 0.0
    poles = [complex(*p["pole"]) for p in loop["poles"]]
    expected = control.poles(control.feedback(KP * PLANT, 1))
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(expected), atol=1e-12)


def test_loop_at_and_transfer_of_a_continuous_loop(diagram_file, capsys, tmp_path):
    path = diagram_file(p_loop(), 0.01)
    out = tmp_path / "figs"
    argv = [path, "--closed-loop", "--at", "1.3", "--loop-at", "k.y", "--transfer", "r.y",
            "plant.y", "--out", str(out)]  # fmt: skip
    assert analyze.main(argv) == 0
    text = capsys.readouterr().out
    assert "open-loop poles: 0 with Re s > 0, 0 on the imaginary axis" in text
    assert "continuous loop, s = jω: the exact Jacobian" in text
    assert sorted(p.name for p in out.iterdir()) == [
        "analysis-p_loop-loop-k-y-t1.3.png",
        "analysis-p_loop-loop-t1.3.png",
        "analysis-p_loop-r-y-to-plant-y-t1.3.png",
    ]
    data = run_json(capsys, *argv[:-2])
    (component,) = data["loop_transfer"].values()
    assert len(component["gain_crossovers"]) == 2  # the resonance lifts |L| over 1 and back
    assert "exact Jacobian" in data["loop_transfer_method"]
    (pair,) = data["transfer"].values()
    assert pair["dc_gain"] == pytest.approx(KP / (W * W + KP), rel=1e-12)  # closed loop, s = 0


def test_an_untraceable_continuous_loop_says_it_took_differences(diagram_file, capsys):
    middle = FunctionBlock(lambda t, u: (u[0],), inputs={"u": 1}, outputs={"y": 1})
    path = diagram_file(p_loop(middle=middle), 0.01)
    data = run_json(capsys, path, "--closed-loop", "--at", "1.3")
    loop = data["closed_loop"]
    assert loop["method"] == "finite differences"
    assert "'m'" in loop["note"] and "not traced" in loop["note"]


def test_a_hybrid_diagram_gets_its_sampled_loop_with_the_solver_named(diagram_file, capsys):
    C, w, z, base_step, _ = CASES["five ticks a sample"]
    path = diagram_file(hybrid(C, w, z), base_step)
    data = run_json(capsys, path, "--closed-loop", "--at", "1")
    loop = data["closed_loop"]
    assert loop["kind"] == "hybrid" and loop["method"] == "finite differences"
    assert "solver integrating the continuous states between ticks" in loop["note"]
    assert "block 'k' has a discrete state, updated every 0.05 s" in loop["note"]
    poles = [complex(*p["pole"]) for p in loop["poles"]]
    expected = control.poles(control.feedback(C, control.sample_system(plant(w, z), C.dt, "zoh")))
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(expected), atol=1e-6)


def test_a_discrete_diagram_keeps_its_document(tmp_path, capsys):
    path = tmp_path / "hand_loop.yaml"
    path.write_text(HAND_LOOP)
    data = run_json(capsys, str(path), "--closed-loop", "--at", "0.3")
    assert sorted(data) == ["closed_loop", "diagram", "figures"]
    assert "kind" not in data["closed_loop"] and "method" not in data["closed_loop"]
