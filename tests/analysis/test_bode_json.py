"""``blocks analyze DIAGRAM BLOCK --json`` carries the Bode data the figure is drawn from."""

from __future__ import annotations

import json

import numpy as np
import pytest

from blocks.cli.main import main


def test_the_impedance_filter_s_bode_data_is_its_closed_form(capsys):
    assert main(["analyze", "diagrams/figure1.yaml", "impedance", "--json", "--no-plots"]) == 0
    (block,) = json.loads(capsys.readouterr().out)["blocks"]
    bode = block["bode"]
    omega = np.array(bode["omega"])
    assert omega[-1] == pytest.approx(np.pi / 0.001, rel=1e-12)  # up to Nyquist
    channel = next(
        c for c in bode["channels"] if (c["input"], c["output"]) == ("F_error[0]", "xa[0]")
    )
    # xa = F / (M s² + B s + K) with M = 1, B = 10, K = 25 (diagrams/figure1.yaml)
    h = 1.0 / (-(omega**2) + 10j * omega + 25.0)
    written = np.array(channel["written"]["magnitude_db"])
    np.testing.assert_allclose(written, 20 * np.log10(np.abs(h)), atol=1e-9)
    np.testing.assert_allclose(
        channel["written"]["phase_deg"], np.degrees(np.unwrap(np.angle(h))), atol=1e-9
    )
    # the sampled filter agrees far below Nyquist, within the zero-order hold's delay
    low = omega < 1.0
    simulated = np.array(channel["simulated"]["magnitude_db"])
    np.testing.assert_allclose(simulated[low], written[low], atol=1e-3)


def test_the_impedance_filter_s_step_response_is_its_closed_form(capsys):
    assert main(["analyze", "diagrams/figure1.yaml", "impedance", "--json", "--no-plots"]) == 0
    (block,) = json.loads(capsys.readouterr().out)["blocks"]
    step = block["step"]
    channel = next(
        c for c in step["channels"] if (c["input"], c["output"]) == ("F_error[0]", "xa[0]")
    )
    # xa = F / (s² + 10 s + 25): a double pole at -5, so xa(t) = (1 - (1 + 5t) e^(-5t)) / 25
    t = np.array(step["t_written"])
    exact = (1 - (1 + 5 * t) * np.exp(-5 * t)) / 25
    np.testing.assert_allclose(channel["written"], exact, atol=1e-9)
    # the zero-order-hold filter is exact at its samples for a step input
    ts = np.array(step["t_simulated"])
    np.testing.assert_allclose(np.diff(ts), 0.001, rtol=1e-9)
    exact_s = (1 - (1 + 5 * ts) * np.exp(-5 * ts)) / 25
    np.testing.assert_allclose(channel["simulated"], exact_s, atol=1e-9)
