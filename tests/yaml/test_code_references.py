"""``module:function`` references: checked as text at load, imported only to run.

``blocks check`` and ``blocks show`` never import a module a diagram names (a
module that leaves a mark when imported leaves none); ``blocks run`` does.
References walk no attributes: one public module-level name after the colon.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from blocks.cli.main import main
from blocks.diagram_file import DiagramFileError, load_diagram
from blocks.diagram_file.code_reference import CodeNotImported, UnresolvedCode

DIAGRAM = """\
base_step: 0.01
duration: 0.03
blocks:
  c: {type: constant, value: 3.0}
  f:
    type: function
    function: "REFERENCE"
    inputs: {u: 1}
    outputs: {y: 1}
connections: [c.y -> f.u]
record: [f.y]
"""

MODULE = """\
import pathlib
pathlib.Path(__file__).with_name("imported.mark").write_text("ran")

def double(t, u):
    return 2 * u[0]
"""


@pytest.fixture(autouse=True)
def forget_the_modules():
    yield
    for name in [n for n in sys.modules if n.startswith("marking_")]:
        del sys.modules[name]


def diagram(tmp_path: Path, reference: str) -> Path:
    (tmp_path / "marking_models.py").write_text(MODULE)
    package = tmp_path / "marking_package"
    package.mkdir(exist_ok=True)
    (package / "__init__.py").write_text(MODULE.replace("imported.mark", "package.mark"))
    (package / "models.py").write_text(MODULE)
    path = tmp_path / "d.yaml"
    path.write_text(DIAGRAM.replace("REFERENCE", reference))
    return path


@pytest.mark.parametrize("command", [["check"], ["show", "--no-svg"]])
@pytest.mark.parametrize("reference", ["marking_models:double", "marking_package.models:double"])
def test_check_and_show_import_nothing(tmp_path, capsys, command, reference):
    path = diagram(tmp_path, reference)
    assert main([command[0], str(path), *command[1:]]) == 0
    out = capsys.readouterr().out
    assert f"{path}:7:15: {reference}" in out
    assert "not imported" in out
    assert not list(tmp_path.rglob("*.mark"))


def test_run_imports_and_runs_the_function(tmp_path, capsys):
    path = diagram(tmp_path, "marking_models:double")
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plots"]) == 0
    assert (tmp_path / "imported.mark").exists()


def test_the_placeholder_refuses_to_run(tmp_path):
    loaded = load_diagram(diagram(tmp_path, "marking_models:double"), resolve_code=False)
    function = loaded.diagram.blocks["f"].function
    assert isinstance(function, UnresolvedCode)
    assert loaded.unresolved == [f"{tmp_path / 'd.yaml'}:7:15: marking_models:double"]
    assert loaded.imported == []
    with pytest.raises(CodeNotImported, match="marking_models:double was not imported"):
        function(0.0, (1.0,))
    assert not (tmp_path / "imported.mark").exists()


@pytest.mark.parametrize(
    ("reference", "message"),
    [
        ("this:s.join", "after ':' give one module-level function, not a path 's.join'"),
        ("os:__class__.__subclasses__", "not a path '__class__.__subclasses__'"),
        ("os:_exit", "'_exit' starts with '_'"),
        ("os:__import__", "'__import__' starts with '_'"),
        ("__main__:f", "module '__main__' names a dunder"),
        ("os..path:join", "is not a module path"),
        (":f", "give the module before ':'"),
        ("os:", "'' is not a function name"),
        ("os:class", "'class' is not a function name"),
        ("no_such_module_xyz:f", "cannot import module 'no_such_module_xyz'"),
        ("marking_package.nope:f", "no module named 'marking_package.nope'"),
        ("marking_models.sub:f", "'marking_models' is a module, not a package"),
    ],
)
def test_references_that_check_refuses_at_their_line(tmp_path, capsys, reference, message):
    path = diagram(tmp_path, reference)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"{path}:7:15: block 'f' parameter 'function': ")
    assert message in err
    assert not list(tmp_path.rglob("*.mark"))


def test_run_resolves_only_module_level_callables(tmp_path):
    path = diagram(tmp_path, "marking_models:pathlib")
    with pytest.raises(DiagramFileError, match="marking_models:pathlib is a module, not a func"):
        load_diagram(path)
    path.write_text(DIAGRAM.replace("REFERENCE", "marking_models:nothing"))
    with pytest.raises(DiagramFileError, match="module 'marking_models' has no 'nothing'"):
        load_diagram(path)


def test_a_module_that_raises_on_import_is_reported_at_the_reference(tmp_path):
    path = diagram(tmp_path, "marking_broken:f")
    (tmp_path / "marking_broken.py").write_text("raise RuntimeError('no')\n")
    assert load_diagram(path, resolve_code=False).unresolved  # check: not imported, fine
    with pytest.raises(DiagramFileError) as caught:
        load_diagram(path)
    assert str(caught.value) == (
        f"{path}:7:15: block 'f' parameter 'function': "
        "importing module 'marking_broken' failed: RuntimeError: no"
    )


def test_a_loaded_diagram_saves_its_references_back(tmp_path):
    from blocks.diagram_file.save import save_diagram

    loaded = load_diagram(diagram(tmp_path, "marking_models:double"), resolve_code=False)
    out = tmp_path / "saved.yaml"
    save_diagram(loaded.diagram, out, base_step=0.01, duration=0.03)
    assert "marking_models:double" in out.read_text()
    assert load_diagram(out, resolve_code=False).unresolved[0].endswith("marking_models:double")


def test_check_warns_of_a_function_the_module_source_does_not_define(tmp_path, capsys):
    path = diagram(tmp_path, "marking_models:dubble")
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    assert err == (
        f"{path}:7:15: warning: module 'marking_models' defines no 'dubble' at its top level "
        "(its source was read, not run); did you mean double?\n"
    )
    assert not list(tmp_path.rglob("*.mark"))


@pytest.mark.parametrize(
    ("source", "names"),
    [
        ("def f(): pass\nclass K: pass\nx = y = 1\na, (b, *c) = 1, (2, 3)\n", {"f", "K", "x", "y"}),
        ("import os.path\nfrom m import g as h\nif True:\n    def i(): pass\n", {"os", "h", "i"}),
        ("try:\n    import j\nexcept ImportError as e:\n    j = None\n", {"j", "e"}),
        ("for k in []: pass\nwith open('x') as fh: pass\n(n := 1)\n", {"k", "fh", "n"}),
        ("from m import *\n", None),
        ("def __getattr__(name): ...\n", None),
        ("globals()['f'] = print\n", None),
        ("def (:\n", None),
    ],
)
def test_top_level_names_are_read_without_running(source, names):
    from blocks.diagram_file.static_names import top_level_names

    found = top_level_names(source)
    assert found == names if names is None else names <= found
