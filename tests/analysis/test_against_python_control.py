"""The linearized multi-rate loop against python-control's own discrete closed loop.

A PID (tustin, 10 ms) drives a second-order plant simulated at 1 ms. Over the
10 ms hyperperiod the plant sees its input held, so ten 1 ms ZOH steps are one
10 ms ZOH step: python-control's ``feedback(c2d(P, 0.01) * C, 1)`` is an
independent computation of the same closed loop, and its poles must be ours.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from blocks.analysis import linearize_loop
from blocks.analysis.analysis_point import loop_transfer
from blocks.engine import Diagram
from blocks.library import LTI, Saturation, Step, Sum

WN, ZETA, KP, KI, KD, TAU_D = 6.0, 0.2, 40.0, 60.0, 4.0, 0.02
s = control.tf("s")
PLANT = WN**2 / (s**2 + 2 * ZETA * WN * s + WN**2)
PID = KP + KI / s + KD * s / (TAU_D * s + 1)


def pid_loop() -> Diagram:
    d = Diagram("pid")
    d.add("reference", Step(step_time=0.5, final=1.0))
    d.add("error", Sum("+-"))
    d.add("pid", LTI(PID, dt=0.01, method="tustin"))
    d.add("limit", Saturation(-1e6, 1e6))
    d.add("plant", LTI(PLANT, dt=0.001))
    for a, b in [
        ("reference.y", "error.u1"),
        ("plant.y", "error.u2"),
        ("error.y", "pid.u"),
        ("pid.y", "limit.u"),
        ("limit.y", "plant.u"),
    ]:
        d.connect(a, b)
    return d


def reference_loop() -> control.StateSpace:
    plant = control.sample_system(control.ss(PLANT), 0.01, method="zoh")
    pid = control.sample_system(control.ss(PID), 0.01, method="tustin")
    return control.feedback(plant * pid, 1)


def test_closed_loop_poles_match_python_control():
    lin = linearize_loop(pid_loop(), at=2.0)
    assert lin.period_ticks == 10 and lin.dt == pytest.approx(0.01)
    ours = np.sort_complex(lin.poles())
    theirs = np.sort_complex(control.poles(reference_loop()))
    np.testing.assert_allclose(ours, theirs, atol=1e-9)


def test_loop_transfer_matches_python_control():
    L = loop_transfer(pid_loop(), "pid.y", at=2.0)
    plant = control.sample_system(control.ss(PLANT), 0.01, method="zoh")
    pid = control.sample_system(control.ss(PID), 0.01, method="tustin")
    expected = pid * plant  # u -> plant -> error = -y -> pid: G = -C P, L = C P
    for w in (0.3, 3.0, 30.0, 300.0):
        z = np.exp(1j * w * 0.01)
        assert complex(L(z)) == pytest.approx(complex(expected(z)), rel=1e-6)
