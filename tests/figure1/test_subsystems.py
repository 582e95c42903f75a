"""Figure 1 with its structure (figure1_subsystems.yaml: trajectory -> controller -> arm)
computes what figure1.yaml computes, bit for bit, in every engine; the controller used twice
(figure1_two_arms.yaml) keeps its instances apart."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.diagram_file import load_diagram
from blocks.engine.simulator import Simulator

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"

#: figure1.yaml's recorded signals by their names in figure1_subsystems.yaml.
SCOPED = {
    "impedance.xa": "controller.impedance.xa",
    "impedance.xa_dot": "controller.impedance.xa_dot",
    "lambda_filter.v": "controller.lambda_filter.v",
    "controller.Fa": "controller.Fa",
    "controller.theta_hat": "controller.adaptive.theta_hat",
    "xi.y": "controller.xi.y",
    "xi_dot.y": "controller.xi_dot.y",
}


def run(name: str, engine: str, duration: float | None = None):
    loaded = load_diagram(DIAGRAMS / name, duration=duration)
    sim = Simulator(loaded.diagram, base_step=loaded.base_step, engine=engine)
    return sim.run(loaded.duration)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal as IEEE doubles bit for bit (a NaN equals a NaN of the same bits, -0 is not 0)."""
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


@pytest.mark.parametrize("engine", ["interpreted", "python", "compiled"])
def test_figure1_with_subsystems_equals_figure1_bit_for_bit(engine):
    flat = run("figure1.yaml", engine)
    nested = run("figure1_subsystems.yaml", engine)
    assert flat.t[-1] == nested.t[-1] == 10.0
    assert set(nested.signals) == {SCOPED.get(name, name) for name in flat.signals}
    for name, values in flat.signals.items():
        assert same_bits(values, nested[SCOPED.get(name, name)]), name
    assert nested.metadata["engine"] == engine
    assert nested.metadata["units"]["controller.Fa"] == "N"


def test_two_controllers_two_arms_keep_apart():
    flat = run("figure1.yaml", "python", duration=6.0)
    both = run("figure1_two_arms.yaml", "python", duration=6.0)
    # the soft side is figure1.yaml's loop: the stiff side beside it changes nothing in it
    for name in ("arm.x", "arm.F"):
        assert same_bits(flat[name], both[f"soft_{name}"]), name
    assert same_bits(flat["controller.theta_hat"], both["soft.adaptive.theta_hat"])
    # the stiff side touches its nearer wall first, and presses harder
    contact = {
        side: both.t[np.argmax(both[f"{side}_arm.F"][:, 0] < 0)] for side in ("soft", "stiff")
    }
    assert contact["stiff"] < contact["soft"] == pytest.approx(5.05, abs=0.05)
    assert both["stiff_arm.F"][-1, 0] < both["soft_arm.F"][-1, 0] < 0
    assert not np.array_equal(both["soft.adaptive.theta_hat"], both["stiff.adaptive.theta_hat"])
