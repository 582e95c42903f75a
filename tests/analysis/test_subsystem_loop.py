"""The closed loop of a diagram with subsystems, broken at a scoped signal (issue 22, item 7).

``figure1_subsystems.yaml`` computes what ``figure1.yaml`` computes, so its loop broken at the
controller's output ``controller.Fa`` (the subsystem's interface output, the inner port
``controller.adaptive.Fa``) must be Figure 1's loop broken at its ``controller.Fa`` (the
adaptive block, called controller there): the same transfer at every frequency, the same
closed-loop poles. A signal inside a subsystem (``controller.impedance.xa``) is a
transfer's end as any other.
"""

from __future__ import annotations

import cmath
import json
from pathlib import Path

import numpy as np
import pytest

from blocks.analysis.analysis_point import closed_loop_matrix, loop_transfer, signal_transfer
from blocks.analysis.linearize import run_state_at
from blocks.cli.analyze import main
from blocks.diagram_file import load_diagram

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"
AT = 2.0  # s: free motion, a hit of every block


def state_at(stem: str):
    loaded = load_diagram(DIAGRAMS / f"{stem}.yaml")
    return run_state_at(loaded.diagram, at=AT)


@pytest.fixture(scope="module")
def runs():
    return {stem: state_at(stem) for stem in ("figure1", "figure1_subsystems")}


def response(system, w: float) -> np.ndarray:
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    z = cmath.exp(1j * w * system.dt)
    return C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D


def test_the_loop_broken_at_the_subsystems_output_is_figure1s(runs):
    flat_sim, flat_state = runs["figure1"]
    sim, state = runs["figure1_subsystems"]
    ours = loop_transfer(sim, "controller.Fa", state=state)
    theirs = loop_transfer(flat_sim, "controller.Fa", state=flat_state)
    assert ours.dt == theirs.dt == pytest.approx(0.001)
    assert ours.ninputs == ours.noutputs == 2
    assert ours.input_labels == ["controller_Fa[0]_in", "controller_Fa[1]_in"]
    for w in (0.1, 1.0, 12.0, 40.0, 300.0):
        np.testing.assert_allclose(response(ours, w), response(theirs, w), rtol=1e-9, atol=1e-12)
    poles = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(-1.0 * ours)))
    expected = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(-1.0 * theirs)))
    np.testing.assert_allclose(poles, expected, atol=1e-9)
    # the interface's name and the inner port's are one signal: the same loop, exactly
    inner = loop_transfer(sim, "controller.adaptive.Fa", state=state)
    for a, b in zip(
        (ours.A, ours.B, ours.C, ours.D), (inner.A, inner.B, inner.C, inner.D), strict=True
    ):
        assert np.array_equal(a, b)


def test_a_transfer_from_a_signal_inside_a_subsystem(runs):
    flat_sim, flat_state = runs["figure1"]
    sim, state = runs["figure1_subsystems"]
    ours = signal_transfer(sim, "controller.impedance.xa", "arm.x", state=state)
    theirs = signal_transfer(flat_sim, "impedance.xa", "arm.x", state=flat_state)
    for w in (0.5, 5.0, 50.0):
        np.testing.assert_allclose(response(ours, w), response(theirs, w), rtol=1e-9, atol=1e-12)


def test_the_command_breaks_the_loop_at_a_scoped_name(runs, capsys, tmp_path):
    path = str(DIAGRAMS / "figure1_subsystems.yaml")
    args = [path, "--closed-loop", "--at", str(AT), "--loop-at", "controller.Fa"]
    assert main([*args, "--json", "--no-plots"]) == 0
    ours = json.loads(capsys.readouterr().out)
    flat = [str(DIAGRAMS / "figure1.yaml"), *args[1:]]
    assert main([*flat, "--json", "--no-plots"]) == 0
    theirs = json.loads(capsys.readouterr().out)
    assert set(ours["loop_transfer"]) == set(theirs["loop_transfer"])
    for name, loop in ours["loop_transfer"].items():
        assert name.startswith("controller.Fa[")
        assert_close(loop, theirs["loop_transfer"][name])
    assert ours["loop_transfer"]["controller.Fa[1]"]["gain_crossovers"]  # something compared
    # a scoped name that is not there is a user's mistake: one line, exit 2
    assert main([path, "--closed-loop", "--at", str(AT), "--loop-at", "controller.Fb"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert "subsystem 'controller' has no output 'Fb'; its outputs are Fa" in err
    assert not (tmp_path / "figure1_subsystems-analysis").exists()


def assert_close(ours, theirs) -> None:
    """Two JSON documents alike, their numbers to 1e-7 relative (finite differences of
    the same computation, with the states in another order)."""
    if isinstance(ours, dict):
        assert ours.keys() == theirs.keys()
        for key in ours:
            assert_close(ours[key], theirs[key])
    elif isinstance(ours, list):
        assert len(ours) == len(theirs)
        for a, b in zip(ours, theirs, strict=True):
            assert_close(a, b)
    elif isinstance(ours, float):
        assert ours == pytest.approx(theirs, rel=1e-7, abs=1e-9)
    else:
        assert ours == theirs
