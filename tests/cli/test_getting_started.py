"""The getting-started page's example works as the page says."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from blocks.cli.main import main
from blocks.engine.results import Results

PAGE = Path(__file__).resolve().parents[2] / "docs" / "getting-started.md"


def test_the_example_runs_and_its_mistake_reads_as_shown(tmp_path, capsys, monkeypatch):
    text = PAGE.read_text()
    yaml_text = re.findall(r"```yaml\n(.*?)```", text, re.S)[0]
    monkeypatch.chdir(tmp_path)
    Path("mass.yaml").write_text(yaml_text)
    assert main(["run", "mass.yaml", "--out", "mass"]) == 0
    assert Path("mass/position.png").is_file()
    final = Results.load("mass")["mass.y"][-1, 0]
    assert abs(final - 0.08) < 1e-3  # the page says it settles at 0.08 m
    assert main(["run", "mass.yaml", "--out", "stiff", "--set", "k=80", "--no-plots"]) == 0
    Path("mass.yaml").write_text(yaml_text.replace("mass.y -> error.u2", "mass.x -> error.u2"))
    capsys.readouterr()
    assert main(["check", "mass.yaml"]) == 2
    shown = re.search(r"```text\n(mass\.yaml:.*?)\n```", text, re.S).group(1)
    assert capsys.readouterr().err.strip() == shown


def test_the_commands_of_section_4_run_as_written(tmp_path, capsys, monkeypatch):
    text = PAGE.read_text()
    yaml_text = re.findall(r"```yaml\n(.*?)```", text, re.S)[0]
    section = text.split("## 4.")[1].split("## 5.")[0]
    commands = re.findall(r"```bash\n(.*?)```", section, re.S)[0].splitlines()
    inline = re.findall(r'`(--set "[^`]*")`', section)
    assert inline, "the page shows an expression given to --set"
    monkeypatch.chdir(tmp_path)
    Path("mass.yaml").write_text(yaml_text)
    commands += [f"blocks run mass.yaml --out inline --no-plots {option}" for option in inline]
    for line in commands:
        argv = shlex.split(line.split("#")[0])
        assert argv[0] == "blocks"
        assert main(argv[1:]) == 0, (line, capsys.readouterr().err)


def test_the_python_version_of_the_example_gives_the_yaml_run(tmp_path, capsys, monkeypatch):
    text = PAGE.read_text()
    yaml_text = re.findall(r"```yaml\n(.*?)```", text, re.S)[0]
    (python_text,) = [
        block
        for block in re.findall(r"```python\n(.*?)```", text, re.S)
        if 'Diagram("mass")' in block
    ]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(python_text, "getting-started.md", "exec"), namespace)  # the page's code
    printed = capsys.readouterr().out
    assert printed.startswith("<Results completed: t = 0 .. 3 s, 3001 rows, 3 signals")
    Path("mass.yaml").write_text(yaml_text)
    assert main(["run", "mass.yaml", "--out", "mass", "--no-plots"]) == 0
    from_file = Results.load("mass")
    for name in ("target.y", "mass.y", "controller.y"):
        assert (namespace["results"][name] == from_file[name]).all(), name


def test_the_mass_made_continuous_runs_as_the_page_says(tmp_path, monkeypatch):
    text = PAGE.read_text()
    yaml_text = re.findall(r"```yaml\n(.*?)```", text, re.S)[0]
    section = text.split("## 6.")[1]
    continuous_mass = re.findall(r"```yaml\n(.*?)```", section, re.S)[0]
    solver = re.search(r"add `(solver: \{[^`]*\})` at the top level", section).group(1)
    start = yaml_text.index("  mass:")
    end = yaml_text.index("\nconnections:")
    hybrid = yaml_text[:start] + continuous_mass + yaml_text[end:]
    hybrid = hybrid.replace("parameters:", f"{solver}\n\nparameters:", 1)
    monkeypatch.chdir(tmp_path)
    Path("hybrid.yaml").write_text(hybrid)
    assert main(["run", "hybrid.yaml", "--out", "hybrid", "--no-plots"]) == 0
    results = Results.load("hybrid")
    assert abs(results["mass.y"][-1, 0] - 0.08) < 1e-3  # the page: the same 0.08 m
    sampled = Path("sampled.yaml")
    sampled.write_text(yaml_text)
    assert main(["run", "sampled.yaml", "--out", "sampled", "--no-plots"]) == 0
    # The force is held between the controller's samples, so the sampled mass (exact
    # zero-order-hold discretization) and the integrated one are the same solution.
    gap = abs(results["mass.y"] - Results.load("sampled")["mass.y"]).max()
    assert gap < 1e-9


def test_the_controller_as_a_subsystem_gives_the_same_run(tmp_path, capsys, monkeypatch):
    text = PAGE.read_text()
    yaml_text = re.findall(r"```yaml\n(.*?)```", text, re.S)[0]
    section = text.split("## 5.")[1].split("## 6.")[0]
    pd, block, wiring = re.findall(r"```yaml\n(.*?)```", section, re.S)
    nested = (
        yaml_text[: yaml_text.index("  error:")] + block + yaml_text[yaml_text.index("  mass:") :]
    )
    nested = nested[: nested.index("connections:")] + wiring + nested[nested.index("\nplots:") :]
    nested = nested.replace("[controller.y]", "[controller.force]")
    monkeypatch.chdir(tmp_path)
    Path("mass.yaml").write_text(yaml_text)
    Path("nested.yaml").write_text(nested)
    Path("pd.yaml").write_text(pd)
    assert main(["run", "mass.yaml", "--out", "flat", "--no-plots"]) == 0
    assert main(["run", "nested.yaml", "--out", "nested"]) == 0, capsys.readouterr().err
    flat, ours = Results.load("flat"), Results.load("nested")
    assert (flat["mass.y"] == ours["mass.y"]).all()
    assert (flat["controller.y"] == ours["controller.force"]).all()
    assert set(ours.signals) == {"target.y", "mass.y", "controller.force", "controller.error.y"}
    for option in ("controller.Kd=8", "controller.law.dt=0.02"):  # the page's --set examples
        assert main(["run", "nested.yaml", "--out", "set", "--no-plots", "--set", option]) == 0
    # drawn as the page says: the controller a box labelled pd, its inside on the report
    capsys.readouterr()
    assert main(["show", "nested.yaml", "--svg", "nested.svg"]) == 0
    assert "└── controller: pd, 2 blocks" in capsys.readouterr().out
    assert 'data-block="controller" data-type="pd"' in Path("nested.svg").read_text()
    assert main(["show", "nested.yaml", "--no-svg", "--expand", "controller"]) == 0
    assert main(["report", "nested"]) == 0
    assert '<template data-view="controller">' in Path("nested/report.html").read_text()
