"""`blocks analyze` of a continuous LTI block: poles and Bode of the system as written."""

from __future__ import annotations

import control
import numpy as np

from blocks.analysis.frequency_response import frequency_response
from blocks.analysis.lti_report import analyze_lti
from blocks.library import LTI


def test_a_continuous_lti_block_is_reported_as_written():
    system = control.tf([2.0], [1.0, 3.0, 2.0])  # poles -1, -2; DC gain 1
    report = analyze_lti(LTI(system, method="continuous"), "p")
    assert report.continuous
    assert sorted(m.s.real for m in report.simulated_modes) == [-2.0, -1.0]
    assert report.to_json()["nyquist_frequency"] is None
    assert "continuous, integrated as written" in report.table()
    bode = frequency_response(report)
    expected = np.array([2.0 / ((1j * w) ** 2 + 3j * w + 2.0) for w in bode.omega])
    assert np.max(np.abs(bode.channels[0].simulated - expected)) < 1e-12
    assert abs(bode.omega[-1] - 200.0) < 1e-9  # 100 × the fastest pole
