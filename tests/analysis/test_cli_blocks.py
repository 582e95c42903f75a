"""``blocks analyze DIAGRAM BLOCK`` for any block, ``--blocks``, ``--trim``: output and mistakes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.analyze import main

from .test_block_linearization import gravity_force, pid_transfer

FIGURE1 = Path(__file__).resolve().parents[2] / "diagrams" / "figure1.yaml"

PID_LOOP = """\
name: pid_loop
base_step: 0.01
duration: 2.0
parameters: {Kp: 2.0, Ki: 1.5, Kd: 0.3, Tf: 0.05}
blocks:
  reference: {type: step, step_time: 0.1, final: 0.2}
  error: {type: sum, signs: "+-"}
  pid: {type: pid, Kp: Kp, Ki: Ki, Kd: Kd, Tf: Tf, dt: 0.02, lower: -10, upper: 10}
  plant:
    type: lti
    system: {tf: {num: [1], den: [0.5, 1]}}
    dt: 0.01
  clock: {type: function, function: "math:cos", outputs: {y: 1}, feedthrough: false}
connections:
  - reference.y -> error.u1
  - plant.y -> error.u2
  - error.y -> pid.e
  - pid.u -> plant.u
"""


@pytest.fixture
def pid_loop(tmp_path: Path) -> Path:
    path = tmp_path / "pid_loop.yaml"
    path.write_text(PID_LOOP)
    return path


def run_json(argv: list[str], capsys) -> dict:
    assert main([*argv, "--json", "--no-plots"]) == 0
    return json.loads(capsys.readouterr().out)


def test_a_pid_block_is_linearized_to_its_transfer_function(pid_loop, capsys, tmp_path):
    data = run_json([str(pid_loop), "pid", "--at", "0.5"], capsys)
    (lin,) = data["linearized"]
    assert lin["kind"] == "discrete" and lin["dt"] == 0.02 and lin["time"] == 0.5
    assert lin["inputs"] == ["e"] and lin["outputs"] == ["u"]
    import control

    mine = control.ss(lin["A"], lin["B"], lin["C"], lin["D"], 0.02)
    expected = pid_transfer(0.02, 0.0, Kp=2.0, Ki=1.5, Kd=0.3, Tf=0.05)
    for z in np.exp(1j * np.array([0.5, 5.0, 50.0]) * 0.02):
        assert complex(mine(z)) == pytest.approx(complex(expected(z)), rel=1e-12)
    assert lin["operating_point"]["source"] == "the run"
    assert "bode" in lin and "step" in lin and "e -> u" in lin["margins"]
    out = tmp_path / "figures"
    assert main([str(pid_loop), "pid", "--at", "0.5", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Linearized block 'pid' (discrete, sampled every 0.02 s) at t = 0.5 s" in text
    assert sorted(p.name for p in out.iterdir()) == [
        "analysis-pid-bode.png", "analysis-pid-pzmap.png", "analysis-pid-step.png",
    ]  # fmt: skip


def test_a_group_and_an_lti_block_given_values(pid_loop, capsys):
    data = run_json([str(pid_loop), "--blocks", "error,pid", "--at", "1"], capsys)
    (lin,) = data["linearized"]
    assert lin["selection"] == ["error", "pid"] and lin["label"] == "error,pid"
    assert lin["inputs"] == ["error.u1", "error.u2"] and lin["outputs"] == ["pid.u"]
    gains = {(c["input"], c["output"]): c for c in lin["report"]["channels"]}
    assert gains[("error.u2", "pid.u")]["dc_gain_simulated"] is None  # the integral: inf
    # An LTI block keeps its report, unless an operating point is asked for.
    assert main([str(pid_loop), "plant", "--no-plots"]) == 0
    assert capsys.readouterr().out.startswith("LTI block 'plant': sampled every 0.01 s (zoh)")
    data = run_json([str(pid_loop), "plant", "--input", "plant.u=0.5"], capsys)
    assert data["blocks"] == [] and data["linearized"][0]["operating_point"]["inputs"] == {"u": 0.5}


def test_the_arm_of_figure1_trimmed_at_its_start_position(capsys):
    data = run_json([str(FIGURE1), "arm", "--trim", "--target", "arm.x=0.5,0"], capsys)
    (lin,) = data["linearized"]
    point = lin["operating_point"]
    q1, q2 = point["states"]["arm.state[0]"], point["states"]["arm.state[1]"]
    force = [point["inputs"]["Fa[0]"], point["inputs"]["Fa[1]"]]
    np.testing.assert_allclose(force, gravity_force(q1, q2), rtol=1e-9)
    assert point["outputs"]["x[0]"] == pytest.approx(0.5, abs=1e-12)
    assert lin["trim"]["largest_residual"] < 1e-9 and lin["trim"]["targets"] == {
        "x[0]": 0.5,
        "x[1]": 0.0,
    }


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--blocks", "pid,nope"], "no block called 'nope' in diagram 'pid_loop'"),
        (["clock"], "block 'clock' (function) cannot be linearized: FunctionBlock runs Python"),
        (["pid", "--target", "pid.u=1"], "--target needs --trim"),
        (["pid", "plant", "--trim"], "--trim, --state and --input need one block"),
        (["pid", "--state", "pid.state[0]=abc"], "--state 'pid.state[0]=abc': the values must"),
        (["pid", "--state", "pid.state[5]=1"], "'pid.state[5]': block 'pid' has the states"),
        (["pid", "--input", "pid.e=1,2"], "'pid.e' has 1 component(s): give 1 value(s), got 2"),
        (["pid", "--at", "0.01"], "t = 0.01 s is not a sample of pid (every 0.02 s from 0 s)"),
        (["pid", "--blocks", "plant"], "give either BLOCK names, each linearized alone, or"),
        (
            [
                "pid",
                "--trim",
                "--input",
                "pid.e=0",
                "--target",
                "pid.u=1",
                "--state",
                "pid.state=0,0",
            ],
            "the trim of pid did not converge",
        ),
    ],
)
def test_mistakes_are_one_line_and_exit_2(pid_loop, capsys, tmp_path, argv, message):
    out = tmp_path / "figures"
    assert main([str(pid_loop), *argv, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line.startswith("blocks analyze: error: ") and message in line
    assert not out.exists()


def test_a_target_out_of_reach_of_the_arm_does_not_converge(capsys):
    code = main([str(FIGURE1), "arm", "--trim", "--target", "arm.x=2.5,0", "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "the trim of arm did not converge" in err and "x[0] - 2.5" in err
