"""LTI block analysis against closed forms: the impedance and λ filters of Figure 1."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from blocks.analysis import analyze_lti
from blocks.analysis.modes import continuous_mode, discrete_mode
from blocks.errors import DiagramError
from blocks.library import Gain, ImpedanceFilter, LambdaFilter

from .filters import impedance_block, lambda_block

T = 0.001


@pytest.mark.parametrize("make", [impedance_block, ImpedanceFilter], ids=["reference", "library"])
def test_impedance_filter_has_a_double_pole_at_minus_five_per_axis(make):
    report = analyze_lti(make(), "impedance")
    assert len(report.written_modes) == 4  # two axes, a double pole each
    for mode in report.written_modes:
        assert mode.pole == pytest.approx(-5.0, abs=1e-6)
        assert mode.natural_frequency == pytest.approx(5.0, abs=1e-6)  # sqrt(K/M)
        assert mode.damping == pytest.approx(1.0, abs=1e-6)  # B / (2 sqrt(K M))
    # Per axis: each input excites its own double pole.
    per_input = list(report.poles_by_input.values())
    assert [len(p) for p in per_input] == [2, 2]
    assert all(p == pytest.approx(-5.0, abs=1e-6) for poles in per_input for p in poles)
    assert "seen from each input" in report.table()


@pytest.mark.parametrize("make", [impedance_block, ImpedanceFilter], ids=["reference", "library"])
def test_impedance_filter_simulated_poles_are_exp_sT(make):
    report = analyze_lti(make(), "impedance")
    for mode in report.simulated_modes:
        assert mode.pole == pytest.approx(math.exp(-5.0 * T), abs=1e-9)
        assert mode.s == pytest.approx(-5.0, abs=1e-4)
        assert mode.damping == pytest.approx(1.0, abs=1e-4)


def test_impedance_filter_channels_and_dc_gains():
    report = analyze_lti(impedance_block(), "impedance")
    labels = [c.channel.label for c in report.channels]
    # The x axis does not drive the y outputs: six channels, not twelve.
    assert labels == [
        "F[0] -> xa[0]",
        "F[1] -> xa[1]",
        "F[0] -> xa_dot[0]",
        "F[1] -> xa_dot[1]",
        "F[0] -> xa_ddot[0]",
        "F[1] -> xa_ddot[1]",
    ]
    position = report.channels[0]
    assert position.dc_gain_written == pytest.approx(1 / 25)  # 1/K
    assert position.dc_gain_simulated == pytest.approx(1 / 25, rel=1e-9)
    assert position.zeros_written == []  # 1/(M s² + B s + K) has none
    velocity = report.channels[2]
    assert velocity.dc_gain_written == pytest.approx(0.0, abs=1e-12)
    assert velocity.zeros_written == [0.0]  # s/(M s² + B s + K)
    assert velocity.zeros_simulated[0] == pytest.approx(1.0, abs=1e-9)  # s = 0 -> z = 1
    acceleration = report.channels[4]
    assert acceleration.zeros_written == [0.0, 0.0]  # s²/(M s² + B s + K)


@pytest.mark.parametrize(
    "make",
    [lambda lam, Kv: lambda_block(lam=lam, Kv=Kv), lambda lam, Kv: LambdaFilter(lam=lam, Kv=Kv)],
    ids=["reference", "library"],
)
def test_lambda_filter_pole_and_zero(make):
    lam, Kv = 15.0, 20.0
    report = analyze_lti(make(lam, Kv), "lambda_filter")
    poles = [m.pole for m in report.written_modes]
    assert len(poles) == 2  # one per axis
    assert all(p == pytest.approx(-lam, abs=1e-9) for p in poles)
    for mode in report.simulated_modes:
        assert mode.pole == pytest.approx(math.exp(-lam * T), abs=1e-12)
    labels = [c.channel.label for c in report.channels]
    assert labels == ["e0[0] -> v[0]", "e0_dot[0] -> v[0]", "e0[1] -> v[1]", "e0_dot[1] -> v[1]"]
    e0, e0_dot = report.channels[:2]
    assert e0.zeros_written == []
    assert e0.dc_gain_written == pytest.approx(30.0 / lam)  # Kp / λ
    assert e0_dot.zeros_written[0] == pytest.approx(-Kv)  # (s + Kv)/(s + λ)
    assert e0_dot.dc_gain_written == pytest.approx(Kv / lam)


def test_tustin_maps_poles_bilinearly():
    report = analyze_lti(impedance_block(dt=0.01, method="tustin"), "impedance")
    s = -5.0
    expected = (1 + s * 0.01 / 2) / (1 - s * 0.01 / 2)
    for mode in report.simulated_modes:
        assert mode.pole == pytest.approx(expected, abs=1e-6)


def test_mode_formulas():
    wn, zeta = 7.0, 0.3
    s = complex(-zeta * wn, wn * math.sqrt(1 - zeta**2))
    m = continuous_mode(s)
    assert m.natural_frequency == pytest.approx(wn)
    assert m.damping == pytest.approx(zeta)
    d = discrete_mode(np.exp(s * 0.002), 0.002)
    assert d.s == pytest.approx(s)
    assert d.damping == pytest.approx(zeta)
    assert discrete_mode(1.0316, 0.001).s.real == pytest.approx(math.log(1.0316) / 0.001)
    assert not discrete_mode(1.0316, 0.001).stable


def test_table_and_json():
    report = analyze_lti(impedance_block(), "impedance")
    text = report.table()
    assert "-5" in text and "0.99501248" in text
    data = json.loads(json.dumps(report.to_json()))
    assert data["block"] == "impedance"
    assert data["written"]["poles"][0]["natural_frequency"] == pytest.approx(5.0)
    assert data["simulated"]["poles"][0]["abs_z"] == pytest.approx(math.exp(-0.005))


def test_not_an_lti_block():
    with pytest.raises(DiagramError, match="not an LTI block"):
        analyze_lti(Gain(2.0), "g")


def test_library_impedance_filter_with_other_gains():
    # M = 2, B = 4, K = 50: s = -1 ± 4.899j, wn = 5, zeta = 0.2.
    report = analyze_lti(ImpedanceFilter(M=2.0, B=4.0, K=50.0, dt=0.002), "impedance")
    for mode in report.written_modes:
        assert mode.natural_frequency == pytest.approx(5.0)
        assert mode.damping == pytest.approx(0.2)
    for mode in report.simulated_modes:
        assert abs(mode.pole) == pytest.approx(math.exp(-1.0 * 0.002))
        assert mode.s.real == pytest.approx(-1.0)
        assert abs(mode.s.imag) == pytest.approx(math.sqrt(24.0))


def test_block_given_a_discrete_system(tmp_path):
    import control

    from blocks.analysis.lti_plots import write_lti_figures
    from blocks.library import LTI

    # A discrete first-order lag, written in z: y = 0.2/(z - 0.8) u, sampled every 0.05 s.
    block = LTI(control.tf([0.2], [1, -0.8], 0.05))
    report = analyze_lti(block, "lag")
    assert report.written is None and report.written_modes == []
    (mode,) = report.simulated_modes
    assert mode.pole == pytest.approx(0.8)
    assert mode.s == pytest.approx(math.log(0.8) / 0.05)
    assert report.channels[0].dc_gain_simulated == pytest.approx(1.0)  # 0.2 / (1 - 0.8)
    assert "As written" not in report.table()
    paths = write_lti_figures(report, tmp_path)
    assert [p.name for p in paths] == ["lag-bode.png", "lag-pzmap.png", "lag-step.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)
