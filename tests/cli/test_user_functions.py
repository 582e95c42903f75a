"""A diagram's ``module:function`` that is missing, broken or returns the wrong shape.

Each is one clear line naming the block: exit 2 when the file cannot be loaded, exit 1 when
the function fails in the run (with the results up to there saved).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from blocks.cli.main import main

DIAGRAM = """\
base_step: 0.01
duration: 0.05
blocks:
  src: {type: sine, width: 2}
  square:
    type: function
    function: FUNCTION
    inputs: {u: 2}
    outputs: OUTPUTS
connections:
  - src.y -> square.u
record: [src.y]
"""

MODELS = """\
def square(t, u):
    return u[0] ** 2 + u[1] ** 2

def pair(t, u):
    return (u[0], u[1])

def three(t, u):
    return (u[0],), (u[1],), (0.0,)

def counter_output(t, state, inputs):
    return (state[0],)  # a number where the port's tuple belongs: should be ((state[0],),)

def counter_update(t, state, inputs):
    return (state[0] + 1.0,)
"""

COUNTER = """\
base_step: 0.01
duration: 0.05
blocks:
  counter:
    type: discrete_callable
    output: user_function_models:counter_output
    update: user_function_models:counter_update
    initial_state: [0.0]
    outputs: {n: 1}
    feedthrough: false
  g: {type: gain}
connections:
  - counter.n -> g.u
record: [g.y]
"""


@pytest.fixture(autouse=True)
def forget_the_module():
    yield
    sys.modules.pop("user_function_models", None)


def run(tmp_path: Path, capsys, function: str, outputs: str = "{y: 1}") -> tuple[int, str]:
    (tmp_path / "user_function_models.py").write_text(MODELS)
    text = DIAGRAM.replace("FUNCTION", function).replace("OUTPUTS", outputs)
    (tmp_path / "d.yaml").write_text(text)
    code = main(["run", str(tmp_path / "d.yaml"), "--out", str(tmp_path / "out"), "--no-plots"])
    return code, capsys.readouterr().err


def test_the_function_runs(tmp_path, capsys):
    code, err = run(tmp_path, capsys, "user_function_models:square")
    assert code == 0, err


@pytest.mark.parametrize(
    ("function", "message"),
    [
        ("user_function_models:squar", "module 'user_function_models' has no 'squar'"),
        ("no_such_module:square", "cannot import module 'no_such_module'"),
    ],
)
def test_a_function_that_does_not_exist(tmp_path, capsys, function, message):
    code, err = run(tmp_path, capsys, function)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith(f"{tmp_path / 'd.yaml'}:7:15: block 'square' parameter 'function': ")
    assert message in lines[0]


def test_a_function_returning_too_many_values(tmp_path, capsys):
    code, err = run(tmp_path, capsys, "user_function_models:pair")
    assert code == 1
    assert (  # among the lines: a run may print notes before it
        "blocks run: t = 0 s (tick 0): block 'square' failed in output(): ValueError: "
        "function user_function_models:pair returned 2 values for output y of width 1"
    ) in err.splitlines()


def test_a_function_returning_too_many_ports(tmp_path, capsys):
    code, err = run(tmp_path, capsys, "user_function_models:three", outputs="{a: 1, b: 1}")
    assert code == 1
    assert any(
        line.endswith(
            "block 'square' failed in output(): ValueError: function "
            "user_function_models:three returned 3 port values; its outputs are a (1), b (1)"
        )
        for line in err.splitlines()
    )


def test_a_stateful_callable_returning_a_bare_number_is_named(tmp_path, capsys):
    """It used to fail in the block it feeds ('g': 'float' object is not iterable)."""
    (tmp_path / "user_function_models.py").write_text(MODELS)
    (tmp_path / "d.yaml").write_text(COUNTER)
    code = main(["run", str(tmp_path / "d.yaml"), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 1
    assert (
        "blocks run: t = 0 s (tick 0): block 'counter' failed in output(): ValueError: "
        "output function user_function_models:counter_output returned (0.0,); it must return "
        "one tuple per output port, of the port's width: n (1)"
    ) in err.splitlines()


def test_check_imports_nothing_but_warns_of_a_misspelt_function(tmp_path, capsys):
    (tmp_path / "user_function_models.py").write_text(MODELS)
    (tmp_path / "d.yaml").write_text(
        DIAGRAM.replace("FUNCTION", "user_function_models:squar").replace("OUTPUTS", "{y: 1}")
    )
    assert main(["check", str(tmp_path / "d.yaml")]) == 0
    captured = capsys.readouterr()
    assert "user_function_models" not in sys.modules
    assert "defines no 'squar' at its top level" in captured.err
    assert f"{tmp_path / 'd.yaml'}:7:15: user_function_models:squar" in captured.out
