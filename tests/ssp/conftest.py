"""Fixtures of the SSP tests: packages exported once per session (each FMU is a gcc compile).

A fixture that compiles skips its tests, with the reason, where no C compiler works.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from blocks.diagram_file import load_diagram
from blocks.engine import Diagram
from blocks.library import Constant, block_class
from fmu.ssp.writer import export_ssp
from tests.fmu.native_tools import require_c_compiler

ROOT = Path(__file__).resolve().parents[2]
FIGURE1 = ROOT / "diagrams" / "figure1.yaml"
#: A constant actuator force (N) that pushes the arm into the wall within 2 s.
FA = (3.0, 12.0)
#: Seconds simulated by the open-loop runs.
OPEN_LOOP_DURATION = 1.0
#: The controller side of Figure 1, one component; the arm is the other.
CONTROLLER = (
    "trajectory,Fd,force_error,impedance,x0,x0_dot,x0_ddot,xi,xi_dot,lambda_filter,controller"
)


def open_loop_diagram(fa: tuple[float, float] = FA) -> Diagram:
    """The arm (a stiffer wall than the default, so that a parameter value travels) pushed by Fa."""
    d = Diagram("open_arm")
    d.add("Fa", Constant(list(fa), unit="N"))
    d.add("arm", block_class("two_link_arm")(ke=2000.0))
    d.connect("Fa.y", "arm.Fa")
    d.record("arm.x", "arm.q", "arm.qd", "arm.F")
    return d


@pytest.fixture(scope="session")
def open_loop_ssp(tmp_path_factory) -> Path:
    """The open loop as a package: components Fa and arm, FMI 2.0."""
    require_c_compiler()
    path = tmp_path_factory.mktemp("ssp") / "open_arm.ssp"
    return export_ssp(open_loop_diagram(), path, duration=OPEN_LOOP_DURATION)


@pytest.fixture(scope="session")
def figure1_ssp(tmp_path_factory) -> Path:
    """Figure 1 (2 s) as two components: ctrl (the controller side, grouped) and arm."""
    require_c_compiler()
    loaded = load_diagram(FIGURE1, duration=2.0)
    path = tmp_path_factory.mktemp("ssp") / "figure1.ssp"
    groups = {"ctrl": CONTROLLER.split(",")}
    return export_ssp(loaded.diagram, path, duration=2.0, groups=groups)
