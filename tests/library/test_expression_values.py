"""An expression's value computed with ops: floats, members arrays and the evaluator agree."""

from __future__ import annotations

import numpy as np
import pytest

from blocks.expressions import parse_expression
from blocks.library.expression_values import expression_value

TEXTS = [
    "1 if not (x > 1 and x < 3) else 0",
    "(x > 2 or x < 0.5) * x**2",
    "max(x, 1.5) - min(x, 2, 4) + abs(x - 2) * sign(x - 2)",
    "sin(pi * x) / (1 + x**2) if x > 0 else cos(x)",
]


@pytest.mark.parametrize("text", TEXTS)
def test_members_arrays_give_each_member_s_float_value(text):
    tree = parse_expression(text).tree
    xs = np.array([-1.0, 0.25, 1.0, 2.0, 2.5, 5.0])
    per_member = expression_value(tree, {"x": xs})
    for i, x in enumerate(xs):
        one = expression_value(tree, {"x": float(x)})
        assert per_member[i] == one, (text, x)
        assert one == parse_expression(text).evaluate({"x": float(x)}), (text, x)
