"""The ``blocks`` command line: outputs, exit codes, --set, and no tracebacks for user mistakes."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.common import parse_sets, shipped_diagram
from blocks.cli.main import main
from blocks.cli.progress import ProgressBar
from blocks.engine.results import Results

ROOT = Path(__file__).resolve().parents[2]
PID = ROOT / "diagrams" / "pid_multirate.yaml"


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_run_writes_results_plots_and_metadata(tmp_path, capsys):
    code, out, err = run_cli(capsys, "run", PID, "--out", tmp_path, "--duration", "1.0")
    assert code == 0, err
    for name in (
        "results.npz",
        "results.csv",
        "metadata.json",
        "diagram.yaml",
        "step_response.png",
    ):
        assert (tmp_path / name).is_file(), name
    meta = json.loads((tmp_path / "metadata.json").read_text())
    assert meta["status"] == "completed"
    assert meta["plots"][0]["file"] == "step_response"
    effort = meta["plots"][0]["axes"][1]
    assert effort["hlines"] == [{"value": 10.0, "label": ""}, {"value": -10.0, "label": ""}]
    assert effort["signals"] == [
        {"name": "limit.y", "component": None, "label": "saturated effort"}
    ]
    assert meta["parameters"]["Kp"] == 3.0
    results = Results.load(tmp_path)
    assert results.t[-1] == pytest.approx(1.0)
    assert "pid_multirate: completed" in out


def test_set_overrides_parameters_and_block_parameters(tmp_path, capsys):
    base, changed = tmp_path / "base", tmp_path / "changed"
    assert run_cli(capsys, "run", PID, "--out", base, "--no-plots")[0] == 0
    code, _, err = run_cli(
        capsys, "run", PID, "--out", changed, "--no-plots", "--set", "Kp=1.5",
        "--set", "limit.upper=2 * u_max / 10",
    )  # fmt: skip
    assert code == 0, err
    a, b = Results.load(base), Results.load(changed)
    assert not np.allclose(a["plant.y"], b["plant.y"])
    assert b["limit.y"].max() == pytest.approx(2.0)
    assert a["limit.y"].max() == pytest.approx(10.0)
    meta = json.loads((changed / "metadata.json").read_text())
    assert meta["overrides"] == {"Kp": "1.5", "limit.upper": "2 * u_max / 10"}
    assert meta["parameters"]["Kp"] == 1.5


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("Kp", "write NAME=VALUE"),
        ("a..b=1", "is not NAME, BLOCK.PARAM or SUBSYSTEM.BLOCK.PARAM"),
        ("=3", "NAME=VALUE"),
    ],
)
def test_malformed_set_is_a_usage_error(capsys, item, message, tmp_path):
    code, _, err = run_cli(capsys, "run", PID, "--out", tmp_path, "--set", item)
    assert code == 2 and message in err and "Traceback" not in err


def test_parse_sets():
    assert parse_sets(["k=5", " arm.m1 = [1, 2] "]) == {"k": "5", "arm.m1": "[1, 2]"}


def test_diagram_errors_exit_2_with_locations(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("blocks:\n  g:\n    type: gian\n  h:\n    type: gain\n    KK: 1\n")
    code, _, err = run_cli(capsys, "check", bad)
    assert code == 2
    assert err.splitlines() == [
        f"{bad}:3:11: block 'g': unknown block type 'gian'; did you mean gain? (see `blocks list`)",
        f"{bad}:6:5: block 'h': gain has no parameter 'KK'; did you mean 'K'? "
        "(its parameters: K, width)",
        "2 errors",
    ]
    code, _, err = run_cli(capsys, "run", bad, "--out", tmp_path / "r")
    assert code == 2 and not (tmp_path / "r").exists()


def test_no_traceback_in_a_real_process(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("blocks: [1, 2]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "blocks", "check", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"{bad}:1:9: 'blocks' must be a mapping")
    assert "Traceback" not in proc.stderr


def test_check_reports_ok(capsys):
    code, out, _ = run_cli(capsys, "check", PID)
    assert code == 0 and out.startswith(f"{PID}: ok (5 blocks, 5 connections, 3 recorded")


DIVERGING = """\
base_step: 0.01
duration: 1.0
blocks:
  one: {type: constant, value: 1.0}
  acc: {type: sum, signs: "++"}
  grow: {type: gain, K: 1e200}
  delay: {type: unit_delay}
connections:
  - one.y -> acc.u1
  - delay.y -> grow.u
  - grow.y -> acc.u2
  - acc.y -> delay.u
record: [acc.y]
plots:
  - signals: [acc.y]
"""


def test_a_failed_run_keeps_its_partial_results_and_exits_1(tmp_path, capsys):
    path = tmp_path / "diverging.yaml"
    path.write_text(DIVERGING)
    code, _, err = run_cli(capsys, "run", path, "--out", tmp_path / "out")
    assert code == 1
    assert "not finite" in err and "Traceback" not in err
    results = Results.load(tmp_path / "out")
    assert results.status == "failed"
    assert 0 < len(results.t) < 101
    values = results["acc.y"]
    assert np.all(np.isfinite(values[:-1])) and not np.isfinite(values[-1, 0])  # the failing tick


INTERRUPTING = """\
base_step: 0.001
duration: 10.0
blocks:
  stop: {type: function, function: "stopper:stop_at_20ms", feedthrough: false}
record: [stop.y]
"""


def test_ctrl_c_stops_cleanly_and_keeps_results(tmp_path, capsys):
    (tmp_path / "stopper.py").write_text(
        textwrap.dedent(
            """
            def stop_at_20ms(t):
                if t >= 0.02:
                    raise KeyboardInterrupt
                return t
            """
        )
    )
    path = tmp_path / "interrupt.yaml"
    path.write_text(INTERRUPTING)
    code, out, _ = run_cli(capsys, "run", path, "--out", tmp_path / "out")
    assert code == 130
    assert "interrupted, 0.019 s simulated" in out
    results = Results.load(tmp_path / "out")
    assert results.status == "interrupted"
    assert results.t[-1] < 0.02


def test_profile_prints_a_table(tmp_path, capsys):
    code, out, _ = run_cli(capsys, "run", PID, "--out", tmp_path, "--no-plots", "--profile")
    assert code == 0
    header, *rows = out.splitlines()
    assert header.split() == ["block", "share", "µs/call", "calls"]
    named = {r.split()[0] for r in rows if r and not r.startswith(("(", "profiled", "pid_"))}
    assert named == {"plant", "limit", "pid", "error", "reference"}


def test_show_prints_the_schedule_and_draws_svg(tmp_path, capsys):
    svg = tmp_path / "pid.svg"
    code, out, _ = run_cli(capsys, "show", PID, "--svg", svg)
    assert code == 0
    # the recorders copy their inputs after every output of the tick
    assert "execution order: reference -> plant -> error -> pid -> limit, then recorder\n" in out
    assert "pid: lti, every 10 ticks (0.01 s)" in out
    assert "  in  u2 [1] <- plant.y" in out
    root = ET.parse(svg).getroot()
    texts = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
    for name in ("reference", "error", "pid", "limit", "plant"):
        assert name in texts
    paths = [
        p
        for p in root.iter("{http://www.w3.org/2000/svg}path")
        if p.find("{http://www.w3.org/2000/svg}title") is not None
    ]
    assert len(paths) == 5  # one arrow per connection (the recorder is not drawn)


def test_list_describes_every_block_type(capsys):
    from blocks.library.registry import block_types

    code, out, _ = run_cli(capsys, "list")
    assert code == 0
    for name in block_types():
        assert f"\n{name}: " in "\n" + out
    code, out, _ = run_cli(capsys, "list", "gain")
    assert "    K (default 1.0):" in out and "inputs: u [1]; outputs: y [1]" in out
    code, _, err = run_cli(capsys, "list", "gian")
    assert code == 2 and "did you mean gain" in err


def test_plot_redraws_from_saved_results(tmp_path, capsys):
    assert run_cli(capsys, "run", PID, "--out", tmp_path, "--no-plots")[0] == 0
    assert not (tmp_path / "step_response.png").exists()
    code, _, _ = run_cli(capsys, "plot", tmp_path)
    assert code == 0 and (tmp_path / "step_response.png").stat().st_size > 10_000
    code, _, err = run_cli(capsys, "plot", tmp_path / "nothing")
    assert code == 2 and "nothing: no such folder" in err


def test_usage_errors_exit_2(capsys):
    assert run_cli(capsys)[0] == 2
    assert run_cli(capsys, "run", "--bogus")[0] == 2
    assert run_cli(capsys, "--help")[0] == 0


def test_the_shipped_diagram_is_found():
    assert shipped_diagram().name == "figure1.yaml"


def test_progress_bar_waits_a_second_then_reports():
    clock = iter([0.0, 0.5, 1.5, 3.0, 4.0]).__next__
    stream = io.StringIO()
    bar = ProgressBar(10.0, stream=stream, clock=clock)
    bar(100, 1000)  # at 0.5 s: silent
    assert stream.getvalue() == ""
    bar(300, 1000)  # at 1.5 s
    bar(400, 1000)  # same quarter: no new line
    bar(1000, 1000)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("[#########") and "30%" in lines[0] and "t = 3 of 10 s" in lines[0]
    assert "100%" in lines[1]


class _FakeEntryPoint:
    name = "hello"
    value = "tests.cli.hello_command"


def test_plugin_commands_come_from_the_entry_point_group(monkeypatch, capsys):
    import blocks.cli.main as cli_main

    def fake_entry_points(group):
        assert group == "blocks.commands"
        return [_FakeEntryPoint()]

    monkeypatch.setattr(cli_main, "entry_points", fake_entry_points)
    code, out, _ = run_cli(capsys, "hello", "world")
    assert code == 0 and out == "hello world\n"


def test_a_broken_plugin_leaves_the_other_commands(monkeypatch, capsys):
    import blocks.cli.main as cli_main

    class Broken:
        name, value = "broken", "tests.cli.no_such_module"

    monkeypatch.setattr(cli_main, "entry_points", lambda group: [Broken()])
    with pytest.warns(UserWarning, match="command 'broken'"):
        code, _, _ = run_cli(capsys, "check", PID)
    assert code == 0


MEMBERS = """\
base_step: 0.01
duration: 0.5
blocks:
  src: {type: step, step_time: 0.1}
  k: {type: gain, K: {members: [0.5, 1.0, 2.0]}}
  plant:
    type: lti
    system: {tf: {num: [1], den: [0.2, 1]}}
    dt: 0.01
connections: [src.y -> k.u, k.y -> plant.u]
record: [plant.y]
plots: [{title: lags, signals: [plant.y]}]
"""


def test_a_members_run_from_yaml(tmp_path, capsys):
    path = tmp_path / "members.yaml"
    path.write_text(MEMBERS)
    code, _, err = run_cli(capsys, "run", path, "--out", tmp_path / "out")
    assert code == 0, err
    y = Results.load(tmp_path / "out")["plant.y"]
    assert y.shape == (3, 51, 1)
    np.testing.assert_allclose(y[:, -1, 0] / y[1, -1, 0], [0.5, 1.0, 2.0])
    assert (tmp_path / "out" / "lags.png").is_file()


def test_profile_of_a_single_rate_diagram_times_its_blocks(tmp_path, capsys):
    """Single-rate diagrams run fused (blocks inlined); --profile runs them interpreted."""
    path = tmp_path / "single.yaml"
    path.write_text(DIVERGING.replace("K: 1e200", "K: 0.5"))
    code, out, err = run_cli(
        capsys, "run", path, "--out", tmp_path / "out", "--profile", "--no-plots"
    )
    assert code == 0, err
    named = {line.split()[0] for line in out.splitlines()[1:5]}
    assert named == {"one", "acc", "grow", "delay"}


def test_schema_prints_the_loaders_schema(capsys):
    from blocks.diagram_file.schema import diagram_schema

    code, out, _ = run_cli(capsys, "schema")
    assert code == 0 and json.loads(out) == diagram_schema()


XY = """\
base_step: 0.01
duration: 1.0
blocks:
  w: {type: sine, frequency: 1.0, width: 2, phase: 0.5}
record: [w.y]
plots:
  - title: Phase portrait
    signals: ["w.y[1]"]
    x: "w.y[0]"
"""


def test_an_xy_plot_and_a_bad_component(tmp_path, capsys):
    path = tmp_path / "xy.yaml"
    path.write_text(XY)
    code, _, _ = run_cli(capsys, "run", path, "--out", tmp_path / "out")
    assert code == 0 and (tmp_path / "out" / "phase_portrait.png").is_file()
    path.write_text(XY.replace('x: "w.y[0]"', 'x: "w.y[2]"'))
    code, _, err = run_cli(capsys, "check", path)
    assert code == 2 and err.startswith(f"{path}:9:8: w.y has width 2: component [2] does not")
    path.write_text(XY.replace('x: "w.y[0]"', "x: w.y"))
    code, _, err = run_cli(capsys, "check", path)
    assert code == 2 and "x: w.y has width 2; an axis is one component" in err


def test_run_without_a_diagram_says_which_file_and_prefers_the_working_folder_s(
    tmp_path, monkeypatch, capsys
):
    from blocks.cli.main import main

    (tmp_path / "diagrams").mkdir()
    (tmp_path / "diagrams" / "figure1.yaml").write_text(
        "base_step: 0.1\nduration: 0.2\nblocks:\n  c: {type: constant, value: 3}\nrecord: [c.y]\n"
    )
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--no-plots", "--out", "out"]) == 0
    err = capsys.readouterr().err
    assert "blocks run: no diagram given: running diagrams/figure1.yaml" in err
    assert (tmp_path / "out" / "results.csv").read_text().splitlines()[1] == "0.0,3.0"
