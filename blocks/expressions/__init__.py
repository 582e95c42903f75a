"""A safe evaluator of the arithmetic in diagram files: parse, evaluate, compile, differentiate.

An expression is plain arithmetic (``+ - * / ** % //``), comparisons, ``and``/
``or``/``not``, ``a if c else b``, the functions in :data:`FUNCTIONS` (sin cos
tan asin acos atan atan2 sinh cosh tanh exp log log10 sqrt abs sign floor ceil
hypot min max), the constants pi, e, tau, inf, and names whose values the
caller provides. Python's ``eval`` is never used: the text is parsed by
:mod:`ast` and walked against a whitelist, so attribute access, subscripts,
imports, lambdas, strings and unknown functions are refused with an
:class:`ExpressionError` that quotes the offending text.

>>> f = parse_expression("0.5 + 0.15*(1 - cos(pi*t/10))").compile(["t"], {})
>>> round(f(10.0), 12)
0.8
>>> str(parse_expression("a*t**2").derivative("t"))
'a * (2 * t)'
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from blocks.expressions.compile import compile_tree
from blocks.expressions.derivative import derivative as _derivative
from blocks.expressions.evaluate import Guard, Suggest
from blocks.expressions.evaluate import evaluate as _evaluate
from blocks.expressions.nodes import CONSTANTS, FUNCTIONS, Node, free_names, to_text
from blocks.expressions.parse import ExpressionError, parse


class Expression:
    """A parsed expression: immutable, comparable, printable as text that parses back to it."""

    __slots__ = ("_names", "_text", "tree")

    def __init__(self, tree: Node, text: str | None = None) -> None:
        self.tree = tree
        self._text = text if text is not None else to_text(tree)
        self._names = free_names(tree)

    @property
    def names(self) -> frozenset[str]:
        """The free variable names (the constants pi, e, tau, inf are not among them)."""
        return self._names

    @property
    def text(self) -> str:
        """The text the expression was parsed from (or its printed form)."""
        return self._text

    def evaluate(
        self,
        env: Mapping[str, Any],
        guard: Guard | None = None,
        suggest: Suggest | None = None,
        *,
        functions: Mapping[str, Callable[..., Any]] | None = None,
        numpy_errors: str = "raise",
    ) -> Any:
        """The value with names from ``env``: a float, or a numpy array elementwise.

        Lists in ``env`` become arrays. ExpressionError for an undefined name
        (with the closest names) and for arithmetic that fails (log(-1), 1/0).
        ``guard(op, left, right)`` runs before each binary operation and may
        refuse it (ExpressionError): objects with their own arithmetic can cost
        much more than numbers. ``suggest(name, known)`` gives the close names
        of an undefined one (default: difflib's closest three). ``functions``
        implements the extra function names the expression was parsed with
        (:func:`parse_expression`); ``numpy_errors="ignore"`` lets failing array
        arithmetic give NaN or inf where it fails instead of raising.
        """
        return _evaluate(self.tree, env, self._text, guard, suggest, functions, numpy_errors)

    def compile(
        self, variables: Sequence[str], constants: Mapping[str, float] | None = None
    ) -> Callable[..., Any]:
        """A fast function of ``variables`` (positional, in order); names in ``constants`` fold.

        Every free name must be a variable or a constant (ExpressionError
        otherwise). The function works on Python floats with :mod:`math`; it
        raises what the arithmetic raises (ZeroDivisionError, ValueError).
        """
        return compile_tree(self.tree, variables, constants or {}, self._text)

    def derivative(self, variable: str) -> Expression:
        """d/d ``variable``, simplified (names other than ``variable`` are held constant)."""
        return Expression(_derivative(self.tree, variable))

    def __str__(self) -> str:
        return to_text(self.tree)

    def __repr__(self) -> str:
        return f"Expression({str(self)!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Expression) and self.tree == other.tree

    def __hash__(self) -> int:
        return hash(self.tree)


def parse_expression(
    text: str, *, functions: Mapping[str, int] | None = None, signals: bool = False
) -> Expression:
    """Parse ``text``; ExpressionError naming the offending part when it is not allowed.

    ``functions`` accepts more function names, each with its argument count
    (negative: at least that many), over the built-in ones; ``signals`` accepts
    signal references ``block.port`` and ``block.port[i]`` as names (the name
    is the reference's text, e.g. ``"arm.F[0]"``). Both are for callers that
    evaluate with their own functions and values (the metrics of a sweep).
    """
    tree = parse(text, functions, signals)
    return Expression(tree, text.strip() if isinstance(text, str) else None)


__all__ = [
    "CONSTANTS",
    "FUNCTIONS",
    "Expression",
    "ExpressionError",
    "Guard",
    "Suggest",
    "parse_expression",
]
