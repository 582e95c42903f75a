"""The names a Python module defines at its top level, read from its source, never run.

``blocks check`` imports no user code, yet a misspelt ``module:function`` is
worth a word before the run: the module's source is parsed with :mod:`ast`
(which executes nothing) and its top-level definitions, assignments and
imports collected. When the module could define names in ways a reading cannot
follow (``from x import *``, a module ``__getattr__``, ``globals()``,
``exec``), the answer is "cannot tell" (None), and nothing is claimed.
"""

from __future__ import annotations

import ast
from functools import lru_cache
from importlib.machinery import ModuleSpec
from pathlib import Path

#: Largest source read (bytes): a bigger module is not parsed, and nothing is claimed.
MAX_SOURCE_BYTES = 2_000_000

#: Names whose use lets a module define names a reading cannot see.
_DYNAMIC = {"globals", "exec", "eval", "setattr", "vars", "__import__", "__getattr__"}


def module_names(spec: ModuleSpec) -> set[str] | None:
    """The top-level names of the module ``spec`` locates, or None when they cannot be read."""
    origin = spec.origin
    if not origin or not origin.endswith(".py"):
        return None  # built in, frozen, compiled, or a namespace package
    try:
        stat = Path(origin).stat()
    except OSError:
        return None
    if stat.st_size > MAX_SOURCE_BYTES:
        return None
    names = _file_names(origin, stat.st_mtime_ns, stat.st_size)
    return set(names) if names is not None else None


@lru_cache(maxsize=64)
def _file_names(origin: str, mtime_ns: int, size: int) -> frozenset[str] | None:
    """The top-level names of one version of a file (a file named many times is read once)."""
    try:
        source = Path(origin).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    names = top_level_names(source)
    return frozenset(names) if names is not None else None


def top_level_names(source: str) -> set[str] | None:
    """The names ``source`` binds at module level; None if it may bind others dynamically."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return None
    if any(isinstance(n, ast.Name) and n.id in _DYNAMIC for n in ast.walk(tree)):
        return None
    names: set[str] = set()
    for statement in tree.body:
        if not _bind(statement, names):
            return None
    return names


def _bind(statement: ast.stmt, names: set[str]) -> bool:
    """Add the names ``statement`` binds at module level; False if it may bind unknown ones."""
    if isinstance(statement, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        if statement.name == "__getattr__":
            return False
        names.add(statement.name)
    elif isinstance(statement, (ast.Import, ast.ImportFrom)):
        for alias in statement.names:
            if alias.name == "*":
                return False
            names.add(alias.asname or alias.name.split(".")[0])
    elif isinstance(statement, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
        targets = statement.targets if isinstance(statement, ast.Assign) else [statement.target]
        for target in targets:
            names.update(_targets(target))
    else:  # if, try, for, while, with, match: their bodies bind at module level too
        for node in ast.iter_child_nodes(statement):
            if isinstance(node, ast.stmt):
                if not _bind(node, names):
                    return False
            elif isinstance(node, (ast.excepthandler, ast.match_case)):
                if getattr(node, "name", None):
                    names.add(node.name)
                if not all(_bind(inner, names) for inner in node.body):
                    return False
        for node in ast.walk(statement):
            if isinstance(node, ast.NamedExpr):
                names.update(_targets(node.target))
        if isinstance(statement, (ast.For, ast.AsyncFor)):
            names.update(_targets(statement.target))
        if isinstance(statement, (ast.With, ast.AsyncWith)):
            for item in statement.items:
                if item.optional_vars is not None:
                    names.update(_targets(item.optional_vars))
    return True


def _targets(target: ast.expr) -> set[str]:
    """The plain names an assignment target binds (``a``, ``a, b``, ``[a, *b]``)."""
    return {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
