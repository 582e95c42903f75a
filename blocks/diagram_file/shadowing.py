"""Parameters named like the expressions' constants (``tau``, ``e``, ``pi``, ``inf``).

``tau`` is the commonest name of a time constant, so a diagram may define a
parameter of that name: below its definition, the name means the parameter, and
the loader notes at the line that it hides the constant. The parser reads the
constants as numbers that keep their spelling; this turns those back into names.
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass, replace
from typing import Any

from blocks.expressions import Expression
from blocks.expressions.nodes import Node, Num, Var


def with_parameters(expression: Expression, shadowed: set[str]) -> Expression:
    """``expression`` with the constants named in ``shadowed`` read as parameter names."""
    if not shadowed:
        return expression
    tree = _unshadow(expression.tree, shadowed)
    return expression if tree is expression.tree else Expression(tree, expression.text)


def _unshadow(node: Node, shadowed: set[str]) -> Node:
    if isinstance(node, Num):
        return Var(node.name) if node.name in shadowed else node
    if not is_dataclass(node):
        return node
    changes: dict[str, Any] = {}
    for f in fields(node):
        value = getattr(node, f.name)
        if isinstance(value, Node):
            new = _unshadow(value, shadowed)
        elif isinstance(value, tuple) and value and isinstance(value[0], Node):
            new = tuple(_unshadow(v, shadowed) for v in value)
        else:
            continue
        if new is not value and new != value:
            changes[f.name] = new
    return replace(node, **changes) if changes else node
