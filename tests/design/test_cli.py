"""``blocks tune`` and ``blocks fit`` on diagram files: known optima and answers, the files they
write (comments kept), the mistakes located in the file, and a start that cannot be improved."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram

QUADRATIC = """\
name: quadratic
base_step: 0.1
duration: 0.5
parameters:
  a: 0.0                    # the first coordinate
  b: 0.0                    # the second
blocks:
  c:
    type: constant
    value: [a, b]
  g:
    type: gain
    K: 1.0
    width: 2
connections:
  - c.y -> g.u
record: [g.y]
tune:
  parameters:
    a: [-10, 10]
    b: {bounds: [-10, 10], start: 0}
  minimize: mean((g.y[0] - 3)**2) + mean((g.y[1] + 1)**2)
  subject_to:
    - final(g.y[0]) + final(g.y[1]) <= 1
"""


def write(folder: Path, text: str, name: str = "quadratic.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def test_tune_finds_the_constrained_optimum_and_writes_it_in(tmp_path, capsys):
    path = write(tmp_path, QUADRATIC)
    code = main(["tune", str(path), "--out", str(tmp_path / "report"), "--engine", "python"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "blocks tune: iteration 0: cost 10" in err
    assert "the cost went from 10 to 0.5" in out
    tuned = tmp_path / "quadratic.tuned.yaml"
    loaded = load_diagram(tuned)
    assert loaded.parameters["a"] == pytest.approx(2.5, abs=1e-5)
    assert loaded.parameters["b"] == pytest.approx(-1.5, abs=1e-5)
    text = tuned.read_text()
    assert "# the first coordinate" in text and "# the second" in text
    assert text.replace(" ", "").count("a:") == 2  # parameters: and tune: only; nothing added
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    assert report["improved"] and report["parameters"]["a"]["start"] == 0.0
    assert report["cost"]["tuned"] == pytest.approx(0.5, abs=1e-5)
    for name in ("history.csv", "cost.png", "before_after.png"):
        assert (tmp_path / "report" / name).stat().st_size > 0


def test_tune_from_flags_replaces_the_section(tmp_path, capsys):
    path = write(tmp_path, QUADRATIC)
    code = main(["tune", str(path), "--out", str(tmp_path / "r"), "--engine", "python",
                 "--param", "a=-10:2", "--subject-to", "final(g.y[1]) >= 0", "--no-plots",
                 "-o", str(tmp_path / "out.yaml")])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    loaded = load_diagram(tmp_path / "out.yaml")
    assert loaded.parameters["a"] == pytest.approx(2.0, abs=1e-5)
    assert loaded.parameters["b"] == pytest.approx(0.0, abs=1e-5)
    assert not (tmp_path / "r" / "cost.png").exists()


def test_a_start_at_the_optimum_is_kept(tmp_path, capsys):
    text = QUADRATIC.replace("a: 0.0   ", "a: 3.0   ").replace("b: 0.0   ", "b: -1.0  ")
    text = (
        text.replace("start: 0}", "start: -1}")
        .replace("  subject_to:\n", "")
        .replace("    - final(g.y[0]) + final(g.y[1]) <= 1\n", "")
    )
    path = write(tmp_path, text)
    code = main(["tune", str(path), "--out", str(tmp_path / "r"), "--engine", "python"])
    out, _ = capsys.readouterr()
    assert code == 0
    assert "no improvement on the start point" in out and "start values are kept" in out
    loaded = load_diagram(tmp_path / "quadratic.tuned.yaml")
    assert (loaded.parameters["a"], loaded.parameters["b"]) == (3.0, -1.0)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "    a: [-10, 10]",
            "    aa: [-10, 10]",
            r":20:5: tune: no parameter called 'aa'; did you mean a",
        ),
        ("    a: [-10, 10]", "    a: [10, -10]", r":20:8: tune a: the lower bound 10 is not below"),
        ("start: 0}", "start: 20}", r":21:35: tune b: the start 20 is outside its bounds"),
        ("(g.y[0] - 3)", "(g.z[0] - 3)", r":22:19: metric 'minimize': .*no output port 'z'"),
        (
            "    - final(g.y[0]) + final(g.y[1]) <= 1",
            "    - final(g.y[0])",
            r":24:7: subject_to\[0\]: a constraint is one comparison",
        ),
        ("    a: [-10, 10]", "    a: 3", r":20:8: .*a tuned parameter takes its bounds"),
        (
            "    a: [-10, 10]",
            "    c.K: [-10, 10]",
            r":20:5: tune c.K: constant has no parameter 'K'",
        ),
        ("  minimize:", "  method: newton\n  minimize:", r":22:11: .*the method is SLSQP or trust"),
    ],
)
def test_mistakes_in_the_tune_section_are_located(tmp_path, capsys, old, new, message):
    assert old in QUADRATIC
    path = write(tmp_path, QUADRATIC.replace(old, new))
    code = main(["tune", str(path), "--out", str(tmp_path / "r"), "--engine", "python"])
    err = capsys.readouterr().err
    assert code == 2
    assert any(re.search(message, line) for line in err.splitlines()), err
    assert str(path) in err and "Traceback" not in err
    assert not (tmp_path / "quadratic.tuned.yaml").exists()


def test_mistakes_in_the_flags(tmp_path, capsys):
    path = write(tmp_path, QUADRATIC)
    for flags, message in [
        (["--param", "a=1"], "--param 'a=1': write NAME=LOWER:UPPER"),
        (["--minimize", "mean(g.q[0])"], "--minimize: metric '--minimize': "),
        (["--subject-to", "mean(g.y[0])"], "a constraint is one comparison"),
        (["--param", "zz=0:1"], "no parameter 'zz'"),
    ]:
        code = main(["tune", str(path), "--out", str(tmp_path / "r"), *flags])
        err = capsys.readouterr().err
        assert code == 2 and message in err, (flags, err)


LINE = """\
name: line
base_step: 0.1
duration: 2.0
parameters:
  offset: 0.0               # the line's value at t = 0
blocks:
  c:
    type: constant
    value: offset
  r:
    type: ramp
    slope: 0.0
  s:
    type: sum
    signs: "++"
connections:
  - c.y -> s.u1
  - r.y -> s.u2
record: [s.y]
fit:
  parameters:
    offset: ~
    r.slope: {start: 0.1}
  signals:
    s.y[0]: y
"""


def test_fit_is_ordinary_least_squares_on_a_line(tmp_path, capsys):
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 2.0, 21)
    y = 1.5 + 0.75 * t + rng.normal(0.0, 0.05, t.size)
    data = tmp_path / "data.csv"
    data.write_text(
        "t,y\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, y, strict=True))
    )
    path = write(tmp_path, LINE, "line.yaml")
    code = main(["fit", str(path), "--data", str(data), "--out", str(tmp_path / "r"),
                 "--engine", "python"])  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "blocks fit: run 1: cost" in err
    X = np.stack([np.ones_like(t), t], axis=1)
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    fitted = load_diagram(tmp_path / "line.fitted.yaml")
    assert fitted.parameters["offset"] == pytest.approx(beta[0], rel=1e-8)
    assert fitted.diagram.blocks["r"].slope == pytest.approx(beta[1], rel=1e-8)
    assert "# the line's value at t = 0" in (tmp_path / "line.fitted.yaml").read_text()
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    low, high = report["parameters"]["offset"]["interval"]
    assert low < beta[0] < high
    assert "offset = " in out and "95 % interval" in out


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("    s.y[0]: y", "    s.y[3]: y", r":25:5: fit: s.y has width 1: component \[3\]"),
        (
            "    offset: ~",
            "    offset: {start: 0, bounds: [1, 2]}",
            r":22:21: fit offset: the start 0",
        ),
        (
            "    s.y[0]: y",
            "    s.y[0]: y\n  data: ../elsewhere.csv",
            r":26:9: fit: data: .*leads out",
        ),
    ],
)
def test_mistakes_in_the_fit_section_are_located(tmp_path, capsys, old, new, message):
    path = write(tmp_path, LINE.replace(old, new), "line.yaml")
    code = main(["fit", str(path), "--data", str(tmp_path / "d.csv"), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert any(re.search(message, line) for line in err.splitlines()), err


def test_data_that_lack_the_column_are_named(tmp_path, capsys):
    data = tmp_path / "data.csv"
    data.write_text("t,z\n0,1\n1,2\n2,3\n")
    path = write(tmp_path, LINE, "line.yaml")
    code = main(["fit", str(path), "--data", str(data), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and str(data) in err and "'y'" in err, err
