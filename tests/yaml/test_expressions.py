"""The safe evaluator: what it accepts, what it refuses, and its derivatives."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from blocks.errors import ParameterError
from blocks.expressions import Expression, ExpressionError, parse_expression

# -- accepting and evaluating ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "env", "expected"),
    [
        ("1 + 2 * 3", {}, 7.0),
        ("2 ** 3 ** 2", {}, 512.0),
        ("-2 ** 2", {}, -4.0),
        ("7 % 3 + 7 // 2", {}, 4.0),
        ("k_wall / 2", {"k_wall": 1000}, 500.0),
        ("sin(pi / 2) + cos(0) + exp(0) + log(e) + sqrt(4)", {}, 6.0),
        ("atan2(1, 1) * 4", {}, math.pi),
        ("min(3, 1, 2) + max(1, 5) + abs(-2) + hypot(3, 4)", {}, 13.0),
        ("1 if x > 0 else -1", {"x": -3.0}, -1.0),
        ("0 < x <= 1", {"x": 1.0}, True),
        ("x > 0 and 1 / x > 2", {"x": 0.0}, False),  # short-circuit: no division by zero
        ("not x", {"x": 0.0}, True),
        ("tau / 2 - pi", {}, 0.0),
    ],
)
def test_evaluate(text, env, expected):
    assert parse_expression(text).evaluate(env) == pytest.approx(expected)


def test_evaluate_elementwise_on_arrays_and_lists():
    e = parse_expression("2 * q + sin(q)")
    q = [0.0, 1.0]
    np.testing.assert_allclose(e.evaluate({"q": q}), 2 * np.array(q) + np.sin(q))
    e = parse_expression("max(q, 0.5) if 1 > 0 else q")
    np.testing.assert_allclose(e.evaluate({"q": np.array([0.0, 1.0])}), [0.5, 1.0])
    np.testing.assert_allclose(
        parse_expression("q if q > 0.5 else -q").evaluate({"q": [0.0, 1.0]}), [-0.0, 1.0]
    )


def test_names_are_the_free_variables_only():
    e = parse_expression("a * sin(pi * t) + b ** e")
    assert e.names == frozenset({"a", "t", "b"})


def test_expression_error_is_a_parameter_error():
    assert issubclass(ExpressionError, ParameterError)


# -- refusing ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("x.real", "attribute access not allowed in 'x.real'"),
        ("().__class__.__bases__", "attribute access"),
        ("(1).__class__", "attribute access"),
        ("x[0]", "subscripts not allowed"),
        ("__import__('os').system('ls')", "only calls of the math functions"),
        ("__import__('os')", "unknown function '__import__'"),
        ("__builtins__", "names beginning with an underscore are not allowed"),
        ("_x + 1", "names beginning with an underscore"),
        ("lambda: 1", "lambdas not allowed"),
        ("[x for x in y]", "comprehensions not allowed"),
        ("import os", "invalid expression"),
        ("x = 1", "invalid expression"),
        ("'text'", "strings not allowed"),
        ("f'{x}'", "strings not allowed"),
        ("b'x'", "bytes constants not allowed"),
        ("eval('1')", "unknown function 'eval'"),
        ("exec('1')", "unknown function 'exec'"),
        ("open('/etc/passwd')", "unknown function 'open'"),
        ("sni(1)", "did you mean sin"),
        ("sin(x=1)", "keyword arguments are not allowed"),
        ("sin(*x)", "starred arguments not allowed"),
        ("sin(1, 2)", "sin() takes 1 arguments, got 2"),
        ("min(1)", "min() takes at least 2 arguments"),
        ("(x := 1)", "assignments not allowed"),
        ("[1, 2]", "lists (write a vector as a YAML list)"),
        ("x | 1", "operator BitOr is not allowed"),
        ("x is None", "comparison Is is not allowed"),
        ("~x", "bitwise operators"),
        ("sin(1)(2)", "only calls of the math functions"),
        ("1 +", "invalid expression '1 +'"),
        ("", "empty expression"),
    ],
)
def test_refused(text, needle):
    with pytest.raises(ExpressionError) as info:
        parse_expression(text)
    assert needle in str(info.value)


def test_refusal_names_the_column_of_the_offending_part():
    with pytest.raises(ExpressionError) as info:
        parse_expression("1 + 2 * x.y")
    assert info.value.column == 9
    assert "'x.y' (column 9)" in str(info.value)


def test_undefined_name_suggests_the_closest():
    with pytest.raises(ExpressionError, match=r"undefined name 'k_wal'.*did you mean k_wall"):
        parse_expression("2 * k_wal").evaluate({"k_wall": 1.0, "b": 2.0})


def test_non_numeric_names_are_refused():
    with pytest.raises(ExpressionError, match="is a str, not a number"):
        parse_expression("x + 1").evaluate({"x": "os"})


@pytest.mark.parametrize("text", ["log(-1)", "1 / 0", "sqrt(-1)", "10 ** 10 ** 10", "acos(2)"])
def test_arithmetic_failures_are_expression_errors(text):
    with pytest.raises(ExpressionError, match="cannot evaluate"):
        parse_expression(text).evaluate({})


def test_huge_input_is_refused_without_parsing():
    with pytest.raises(ExpressionError, match="longer than"):
        parse_expression("1+" * 6000 + "1")
    with pytest.raises(ExpressionError):
        parse_expression("(" * 500 + "1" + ")" * 500)
    with pytest.raises(ExpressionError, match="more than 100 deep"):
        parse_expression("x+" * 150 + "1")
    e = parse_expression("x+" * 90 + "1")  # deep but allowed: every path works
    assert e.evaluate({"x": 1.0}) == e.compile(["x"])(1.0) == 91.0
    assert e.derivative("x").evaluate({"x": 0.0}) == 90.0


# -- compiling ---------------------------------------------------------------------------------


def test_compile_example_of_the_brief():
    f = parse_expression("0.5 + 0.15*(1 - cos(pi*t/10))").compile(["t"], {})
    for t in (0.0, 1.3, 10.0):
        assert f(t) == 0.5 + 0.15 * (1 - math.cos(math.pi * t / 10))


def test_compile_with_several_variables_and_constants():
    f = parse_expression("a * x + y ** 2 - k").compile(["x", "y"], {"a": 2.0, "k": 1.0})
    assert f(3.0, 4.0) == 2.0 * 3.0 + 16.0 - 1.0
    g = parse_expression("k * 2").compile([], {"k": 3.0})
    assert g() == 6.0
    h = parse_expression("t").compile(["t"])
    assert h(1.5) == 1.5


def test_compile_refuses_unknown_names():
    with pytest.raises(ExpressionError, match=r"undefined name 'b'"):
        parse_expression("a + b").compile(["a"], {})


def test_compile_folds_constants():
    f = parse_expression("sqrt(k) * t").compile(["t"], {"k": 4.0})
    assert f(3.0) == 6.0
    with pytest.raises(ExpressionError, match="constant part"):
        parse_expression("log(k - 5) * t").compile(["t"], {"k": 4.0})


def test_compiled_branches():
    f = parse_expression("t if t < 1 else (2 if 1 <= t < 3 and not t == 2 else 0)").compile(["t"])
    assert [f(x) for x in (0.5, 1.5, 2.0, 4.0)] == [0.5, 2, 0, 0]


# -- derivatives -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("3 * t + 2", "3"),
        ("t ** 2", "2 * t"),
        ("x * y", "y"),
        ("sin(t) + 0 * t", "cos(t)"),
        ("a", "0"),
    ],
)
def test_derivative_simplifies(text, expected):
    variable = "x" if "x" in text else "t"
    assert str(parse_expression(text).derivative(variable)) == expected


def test_trajectory_derivatives_exact():
    e = parse_expression("0.5 + 0.15*(1 - cos(pi*t/10))")
    d1, d2 = e.derivative("t"), e.derivative("t").derivative("t")
    for t in (0.0, 2.5, 7.0):
        assert d1.evaluate({"t": t}) == pytest.approx(
            0.15 * math.pi / 10 * math.sin(math.pi * t / 10)
        )
        assert d2.evaluate({"t": t}) == pytest.approx(
            0.15 * (math.pi / 10) ** 2 * math.cos(math.pi * t / 10)
        )


def test_derivative_of_min_max_and_branches():
    d = parse_expression("max(t, 2 * t - 1)").derivative("t")
    assert d.evaluate({"t": 0.5}) == 1.0 and d.evaluate({"t": 2.0}) == 2.0
    d = parse_expression("t ** 2 if t > 0 else -t").derivative("t")
    assert d.evaluate({"t": 3.0}) == 6.0 and d.evaluate({"t": -1.0}) == -1.0


# -- properties on random expressions -------------------------------------------------------

_UNARY = [
    "sin({})",
    "cos({})",
    "tanh({})",
    "atan({})",
    "exp(sin({}))",
    "sqrt(1 + ({})**2)",
    "log(2 + sin({}))",
    "abs({}) + 1",
    "({})**2",
    "({})**3",
    "-({})",
    "asin(0.5*sin({}))",
    "cosh(sin({}))",
    "hypot({}, 1)",
    "atan2({}, 2)",
    "min({}, 1)",
]
_BINARY = [
    "({}) + ({})",
    "({}) - ({})",
    "({}) * ({})",
    "({}) / (2 + cos({}))",
    "({}) ** 2 + ({})",
    "(2 + sin({})) ** ({})",
]
_LEAVES = st.sampled_from(["x", "y", "0.5", "2", "pi", "x", "x"])


def _expression(depth: int):
    if depth == 0:
        return _LEAVES
    sub = _expression(depth - 1)
    return st.one_of(
        _LEAVES,
        st.builds(lambda f, a: f.format(a), st.sampled_from(_UNARY), sub),
        st.builds(lambda f, a, b: f.format(a, b), st.sampled_from(_BINARY), sub, sub),
    )


EXPRESSIONS = _expression(3)
POINTS = st.floats(min_value=-1.5, max_value=1.5)


@settings(max_examples=150, deadline=None)
@given(EXPRESSIONS, POINTS, POINTS)
def test_derivative_matches_finite_differences(text, x, y):
    e = parse_expression(text)
    d = e.derivative("x")
    h = 1e-6
    try:
        f_plus = e.evaluate({"x": x + h, "y": y})
        f_mid = e.evaluate({"x": x, "y": y})
        f_minus = e.evaluate({"x": x - h, "y": y})
        slope = d.evaluate({"x": x, "y": y})
    except ExpressionError:
        assume(False)
        return
    assume(all(math.isfinite(v) and abs(v) < 1e6 for v in (f_plus, f_minus, slope)))
    forward, backward = (f_plus - f_mid) / h, (f_mid - f_minus) / h
    assume(abs(forward - backward) < 1e-3 * (1 + abs(forward)))  # not at a kink (abs, min)
    numeric = (f_plus - f_minus) / (2 * h)
    assert slope == pytest.approx(numeric, rel=1e-4, abs=1e-4)


@settings(max_examples=150, deadline=None)
@given(EXPRESSIONS, POINTS, POINTS)
def test_compiled_equals_evaluated(text, x, y):
    e = parse_expression(text)
    try:
        expected = e.evaluate({"x": x, "y": y})
    except ExpressionError:
        return
    assert e.compile(["x"], {"y": y})(x) == expected
    assert e.compile(["x", "y"], {})(x, y) == expected


@settings(max_examples=150, deadline=None)
@given(EXPRESSIONS)
def test_printed_text_parses_back_to_the_same_tree(text):
    e = parse_expression(text)
    assert parse_expression(str(e)) == e
    d = e.derivative("x")
    assert parse_expression(str(d)) == d


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="xy01.()+-*/%<>=!&|^~[]{}:,'\"_ abcdefghijklmnopqrstuvwz", max_size=30))
def test_random_text_either_parses_or_raises_expression_error(text):
    try:
        e = parse_expression(text)
    except ExpressionError:
        return
    assert isinstance(e, Expression)
    with contextlib.suppress(ExpressionError):
        e.evaluate({"x": 1.0, "y": 2.0})


def test_a_tree_rebuilt_from_its_children_is_itself_and_can_be_rewritten():
    from blocks.expressions.nodes import Num, Var, children, with_children

    text = "-a + b * c ** 2 if not (a < b <= c) and a or b else max(a, sin(b))"
    tree = parse_expression(text).tree

    def rebuilt(node):
        return with_children(node, tuple(rebuilt(child) for child in children(node)))

    def renamed(node):
        if isinstance(node, Var):
            return Num(2.0) if node.name == "b" else node
        return with_children(node, tuple(renamed(child) for child in children(node)))

    assert rebuilt(tree) == tree
    env = {"a": 0.5, "c": 3.0}
    assert Expression(renamed(tree)).evaluate(env) == parse_expression(text).evaluate(
        env | {"b": 2.0}
    )
