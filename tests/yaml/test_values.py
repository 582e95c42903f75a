"""How YAML values become constructor arguments: expressions, literals, LTI systems, code."""

from __future__ import annotations

import textwrap

import control
import numpy as np
import pytest
import yaml

from blocks.diagram_file import DiagramFileError, load_text
from blocks.diagram_file.annotations import parse_annotation
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.engine.members import Members
from blocks.engine.simulator import Simulator

ENV = {"k": 2.0, "n": 3}


def read(text: str, annotation: str = "Any"):
    """The constructor value of the YAML value ``text`` for a parameter annotated so."""
    raw = yaml.safe_load(text)
    return Reader(env=dict(ENV)).read(raw, parse_annotation(annotation), ("p",))


def load_block(spec: str, parameters: str = "", **options):
    """A block ``b`` fed by a constant ``c`` (width 1) when it has one input ``u``."""
    text = f"base_step: 0.01\nparameters:\n  k: 2.0\n{textwrap.indent(parameters, '  ')}\n"
    text += "blocks:\n  c: {type: constant, value: 1.0}\n  b:\n"
    text += textwrap.indent(textwrap.dedent(spec), "    ")
    text += "connections: [c.y -> b.u]\n"
    return load_text(text, "v.yaml", **options).diagram.blocks["b"]


def same_system(a, b) -> bool:
    sa, sb = control.ss(a), control.ss(b)
    return a.dt == b.dt and all(np.allclose(getattr(sa, m), getattr(sb, m)) for m in "ABCD")


def test_expressions_and_vectors():
    assert read("[k, '2*k', 1]") == [2.0, 4.0, 1]
    assert read("[[k, 0], [0, 'k/2']]") == [[2.0, 0], [0, 1.0]]
    assert read("25") == 25  # a scalar stays a scalar: the block broadcasts it


def test_integral_expressions_become_ints_for_int_parameters():
    value = read("n - 1", "int")
    assert value == 2 and isinstance(value, int)
    with pytest.raises(ValueProblem, match="must be a whole number, got 2.5"):
        read("2.5", "int")
    assert isinstance(read("n - 1", "float"), float)


def test_str_parameters_are_text():
    assert read("'+-+'", "str") == "+-+"
    assert read("k", "str | None") == "k"
    assert read("[a, b]", "Sequence[str]") == ["a", "b"]
    assert read("{y: [u]}", "bool | Mapping[str, Iterable[str]]") == {"y": ["u"]}
    assert read("{u: 2}", "Mapping[str, int] | None") == {"u": 2}


@pytest.mark.parametrize(
    ("literal", "expected"),
    [
        ("{tf: {num: [k], den: [1, 3, 2]}}", control.tf([2.0], [1, 3, 2])),
        ("{tf: '(s + k)/(s**2 + 3*s + 2)'}", control.tf([1, 2.0], [1, 3, 2])),
        ("{ss: {A: [[0, 1], [-2, -3]], B: [[0], [1]], C: [[1, 0]], D: [[0]]}}",
         control.ss([[0, 1], [-2, -3]], [[0], [1]], [[1, 0]], [[0]])),
        ("{zpk: {zeros: [], poles: [-1, -2], gain: k}}", control.zpk([], [-1, -2], 2.0)),
        ("{tf: {num: [1, -0.5], den: [1, -0.9]}, dt: 0.01}",
         control.tf([1, -0.5], [1, -0.9], 0.01)),
        ("{tf: '(z - 0.5)/(z - 0.9)', dt: 0.01}", control.tf([1, -0.5], [1, -0.9], 0.01)),
    ],
)  # fmt: skip
def test_lti_literals(literal, expected):
    assert same_system(read(literal), expected)
    b = load_block(f"type: lti\nsystem: {literal}\ndt: 0.01\n")
    assert same_system(b.system, expected)


def test_members():
    assert read("{members: [1, k, '3*k']}") == Members([1, 2.0, 6.0])


def test_a_function_of_time_is_an_expression_of_t():
    text = """\
    base_step: 0.1
    parameters: {w: 2.0}
    blocks:
      f: {type: time_function, function: "w * t + 1"}
    record: [f.y]
    """
    loaded = load_text(textwrap.dedent(text), "f.yaml")
    results = Simulator(loaded.diagram, base_step=0.1).run(1.0)
    np.testing.assert_allclose(results["f.y"][:, 0], 2.0 * results.t + 1)


def test_python_code_only_through_module_function(tmp_path):
    (tmp_path / "user_models.py").write_text("def double(t, u):\n    return [2 * u[0]]\n")
    text = textwrap.dedent(
        """\
        base_step: 0.1
        blocks:
          c: {type: constant, value: 3.0}
          f: {type: function, function: "user_models:double", inputs: {u: 1}}
        connections: [c.y -> f.u]
        record: [f.y]
        """
    )
    path = tmp_path / "code.yaml"
    path.write_text(text)
    from blocks.diagram_file import load_diagram

    loaded = load_diagram(path)
    assert loaded.imported == ["user_models:double"]
    results = Simulator(loaded.diagram, base_step=0.1).run(0.2)
    assert results["f.y"][-1, 0] == 6.0
    path.write_text(text.replace("user_models:double", "user_models:triple"))
    with pytest.raises(DiagramFileError, match="module 'user_models' has no 'triple'"):
        load_diagram(path)
    path.write_text(text.replace("user_models:double", "no_such_module_xyz:f"))
    with pytest.raises(DiagramFileError, match="cannot import module 'no_such_module_xyz'"):
        load_diagram(path)


def test_a_plain_string_never_imports_code():
    with pytest.raises(ValueProblem, match="attribute access not allowed"):
        read("os.system")
    with pytest.raises(ValueProblem, match="undefined name 'os'"):
        read("os")
    with pytest.raises(ValueProblem, match="invalid expression 'os:system'"):
        read("os:system")  # a reference to code only where the parameter is a callable


def test_overrides_replace_parameters_before_evaluation():
    b = load_block("type: gain\nK: m\n", parameters="m: 2 * k\n", overrides={"k": "5"})
    assert b.K == 10.0
    b = load_block("type: gain\nK: k\n", overrides={"b.K": "[[3]]"})
    assert b.K == [[3]]


def test_annotations_read_from_objects_keep_unions_and_arguments():
    import typing
    from collections.abc import Mapping, Sequence

    from blocks.diagram_file.annotations import annotation_text

    assert annotation_text(str | None) == "str | None"
    assert annotation_text(float) == "float"
    assert annotation_text(Sequence[int]) == "Sequence[int]"
    assert annotation_text(typing.Optional[typing.List[str]]) == "Optional[List[str]]"  # noqa: UP006, UP045
    assert read("k", annotation_text(str | None)) == "k"
    assert read("[a]", annotation_text(typing.Optional[typing.List[str]])) == ["a"]  # noqa: UP006, UP045
    assert read("{u: n}", annotation_text(Mapping[str, int])) == {"u": 3}
