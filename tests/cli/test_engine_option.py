"""``blocks run --engine``: the engine a run used is in metadata.json; one it cannot use: exit 2."""

from __future__ import annotations

import json
from pathlib import Path

from blocks.cli.main import main

DIAGRAM = """\
name: engines
base_step: 0.01
duration: 1
blocks:
  s: {type: sine, frequency: 2}
  g: {type: gain, K: 3}
  {extra}
connections:
  - s.y -> g.u
record: [g.y]
"""


def test_each_engine_runs_and_says_so(tmp_path: Path):
    path = tmp_path / "d.yaml"
    path.write_text(DIAGRAM.replace("{extra}", ""))
    values = {}
    for engine in ("compiled", "python", "interpreted"):
        out = tmp_path / engine
        assert main(["run", str(path), "--engine", engine, "--no-plots", "--out", str(out)]) == 0
        meta = json.loads((out / "metadata.json").read_text())
        assert meta["engine"] == engine
        values[engine] = (out / "results.csv").read_text()
    assert values["compiled"] == values["python"] == values["interpreted"]


def test_compiled_on_a_diagram_with_user_code_is_a_usage_error(tmp_path: Path, capsys):
    path = tmp_path / "d.yaml"
    extra = "f: {type: time_function, function: 'math:sin'}"
    path.write_text(DIAGRAM.replace("{extra}", extra))
    code = main(
        ["run", str(path), "--engine", "compiled", "--no-plots", "--out", str(tmp_path / "r")]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("blocks run: error: --engine compiled: the compiled engine cannot run")
    assert "block 'f' cannot be traced" in err and "the python engine runs it" in err
    assert not (tmp_path / "r").exists()
