"""The exported arm in co-simulation masters that are not ours and not Python-hosted.

libcosimpy (libcosim, FMI 2.0), ecospy's library (FMI 2.0 and 3.0) and the
``ecos`` command-line host that ships with it load the native binary
themselves. Each run, with the input held at FA, must equal the native block.
The ecospy tests skip, saying why, when its native library cannot be loaded
(it needs the system's libtbb12, which ``.ci/run`` installs).
"""

from __future__ import annotations

import numpy as np
import pytest

from .arm_fmus import FA, native_arm, open_loop
from .native_tools import require_ecospy, run_ecos_host

OUTPUTS = [f"{s}[{i}]" for s in ("q", "qd", "x", "x_dot", "F") for i in (1, 2)]
CHECKPOINTS = (500, 1000, 1500, 2000)  # steps of 1 ms


def flat_outputs(results) -> np.ndarray:
    """The outputs of a run, flattened in OUTPUTS order, one row per ms."""
    return np.hstack([results[f"arm.{s}"] for s in ("q", "qd", "x", "x_dot", "F")])


@pytest.fixture(scope="module")
def native():
    """The native block's outputs under Fa = FA."""
    return flat_outputs(open_loop(native_arm(), 2.0))


def _text(name) -> str:
    return name.decode() if isinstance(name, bytes) else str(name)


def test_libcosimpy_runs_the_fmi2_arm(arm_fmu2, native):
    libcosimpy = pytest.importorskip("libcosimpy")  # noqa: F841 - a test dependency
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=1_000_000)  # 1 ms in ns
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(arm_fmu2), instance_name="arm"))
    refs = {_text(v.name): v.reference for v in execution.slave_variables(index)}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    execution.real_initial_value(index, refs["Fa[1]"], FA[0])
    execution.real_initial_value(index, refs["Fa[2]"], FA[1])
    done = 0
    for step in CHECKPOINTS:
        assert execution.step(step - done)
        done = step
        got = observer.last_real_values(index, [refs[n] for n in OUTPUTS])
        assert np.max(np.abs(np.array(got) - native[step])) < 1e-12
    assert CosimVariableType.REAL  # the enum the time series would use


def test_ecospy_runs_the_fmi2_and_fmi3_arm(arm_fmu, native):
    ecospy = require_ecospy()
    ecospy.EcosLib.set_log_level("err")
    structure = ecospy.EcosSimulationStructure()
    structure.add_model("arm", str(arm_fmu))
    structure.add_parameter_set("push", {"arm::Fa[1]": FA[0], "arm::Fa[2]": FA[1]})
    with ecospy.EcosSimulation(structure=structure, step_size=1e-3) as sim:
        sim.init(parameter_set="push")
        done = 0
        for step in CHECKPOINTS:
            sim.step(step - done)
            done = step
            got = np.array([sim.get_real(f"arm::{n}") for n in OUTPUTS])
            assert np.max(np.abs(got - native[step])) < 1e-12
        sim.terminate()


def test_the_ecos_command_line_host_runs_the_arm(arm_fmu, tmp_path):
    columns = [f"instance::{n}" for n in OUTPUTS]
    steps, got = run_ecos_host(arm_fmu, tmp_path, 1e-3, 0.8, columns)
    # The command line gives no inputs: Fa stays 0 and the arm falls (singular at 0.87 s).
    native = flat_outputs(open_loop(native_arm(), 0.8, fa=(0.0, 0.0)))
    # The host writes 6 significant digits: equal to rounding.
    assert len(steps) > 700
    assert np.max(np.abs(got - native[steps])) <= 5.1e-7
    assert np.ptp(got[:, OUTPUTS.index("x[2]")]) > 0.01  # the arm moved
