"""The exported package runs in co-simulation hosts that are not ours: ecos and libcosim.

Both are Jacobi masters (each FMU steps with the others' outputs of the
previous exchange), so a loop through a direct-feedthrough FMU lags one step
behind blocks' own run; the open loop Fa -> arm has no such loop (Fa is
constant), and each host must record what blocks records. The ecos tests skip,
saying why, when ecospy's native library cannot be loaded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.diagram_file import load_diagram
from blocks.engine import Simulator
from fmu.ssp.writer import export_ssp
from tests.fmu.native_tools import require_c_compiler, run_ecos_host

from .conftest import OPEN_LOOP_DURATION, open_loop_diagram

OUTPUTS = [f"{s}[{i}]" for s in ("x", "q", "qd", "F") for i in (1, 2)]
STEP = 1e-3


def flat(results) -> np.ndarray:
    """The arm's recorded outputs in OUTPUTS order, one row per ms."""
    return np.hstack([results[f"arm.{s}"] for s in ("x", "q", "qd", "F")])


@pytest.fixture(scope="module")
def blocks_run(open_loop_ssp) -> np.ndarray:
    """blocks' run of the imported package (equal to the native diagram, test_round_trip)."""
    loaded = load_diagram(open_loop_ssp)
    return flat(Simulator(loaded.diagram).run(loaded.duration))


@pytest.fixture(scope="module")
def open_loop_ssp3(tmp_path_factory) -> Path:
    """The open loop with FMI 3.0 FMUs (ecos runs those too)."""
    require_c_compiler()
    path = tmp_path_factory.mktemp("ssp3") / "open_arm3.ssp"
    return export_ssp(open_loop_diagram(), path, duration=OPEN_LOOP_DURATION, fmi_version="3.0")


def test_libcosim_runs_the_package(open_loop_ssp, blocks_run):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(open_loop_ssp), step_size=1_000_000)  # ns
    assert execution.num_slaves() == 2
    arm = execution.slave_index_from_instance_name("arm")
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(arm)}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    done = 0
    for step in (250, 500, 750, 1000):
        assert execution.step(step - done)
        done = step
        got = np.array(observer.last_real_values(arm, [refs[n] for n in OUTPUTS]))
        assert np.max(np.abs(got - blocks_run[step])) < 1e-12
    ke = observer.last_real_values(arm, [refs["ke"]])
    assert ke == [2000.0]  # the package's parameter binding, applied by libcosim


@pytest.mark.parametrize("fmi", ["2.0", "3.0"])
def test_the_ecos_command_line_host_runs_the_package(
    fmi, open_loop_ssp, open_loop_ssp3, blocks_run, tmp_path
):
    package = open_loop_ssp if fmi == "2.0" else open_loop_ssp3
    columns = [f"arm::{n}" for n in OUTPUTS]
    steps, got = run_ecos_host(package, tmp_path, STEP, OPEN_LOOP_DURATION, columns)
    assert len(steps) >= 999 and steps[0] == 0
    # The host writes the fixed-point text %f (6 decimals): equal to rounding.
    assert np.max(np.abs(got - blocks_run[steps])) <= 5.1e-7
    assert np.ptp(got[:, OUTPUTS.index("F[1]")]) > 1.0  # the arm reached the wall


def test_an_fmi3_package_round_trips_in_blocks(open_loop_ssp3, blocks_run):
    loaded = load_diagram(open_loop_ssp3)
    assert loaded.diagram.blocks["arm"].model_description.fmiVersion == "3.0"
    assert np.array_equal(flat(Simulator(loaded.diagram).run(loaded.duration)), blocks_run)
