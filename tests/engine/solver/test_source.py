"""The integrator source text: one copy of the math, plain functions, four free names."""

import ast
import builtins

import numpy as np

from blocks.engine.solver import exec_solver_source, solver_source
from blocks.engine.solver.binding import SOURCE_GLOBALS
from blocks.engine.solver.tableaus import D8_A, DP_P


def free_names(source):
    """Names the source reads that neither it nor the builtins define."""
    tree = ast.parse(source)
    defined = set(dir(builtins))
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            defined.add(node.name)
            defined.update(a.arg for a in node.args.args)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            defined.add(node.id)
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}
    return used - defined


def test_source_needs_only_np_math_rhs_crossings():
    assert free_names(solver_source()) == set(SOURCE_GLOBALS)
    assert free_names(solver_source("@numba.njit(cache=True)")) == {*SOURCE_GLOBALS, "numba"}


def test_source_is_plain_functions_and_constants():
    tree = ast.parse(solver_source())
    forbidden = (
        ast.ClassDef, ast.Lambda, ast.Try, ast.JoinedStr, ast.Dict, ast.DictComp,
        ast.ListComp, ast.GeneratorExp, ast.Import, ast.ImportFrom, ast.Global, ast.Nonlocal,
        ast.Yield, ast.With,
    )  # fmt: skip
    assert not [type(n).__name__ for n in ast.walk(tree) if isinstance(n, forbidden)]
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            assert not any(isinstance(n, ast.FunctionDef) for n in ast.walk(node) if n is not node)
        else:
            assert isinstance(node, ast.Assign | ast.Expr)  # constants and docstrings


def test_decorator_precedes_every_def():
    decorator = "@numba.njit(cache=True, nogil=True, error_model='numpy')"
    lines = solver_source(decorator).splitlines()
    defs = [k for k, line in enumerate(lines) if line.startswith("def ")]
    assert len(defs) >= 15
    assert all(lines[k - 1] == decorator for k in defs)
    assert sum(line == decorator for line in lines) == len(defs)


def test_tableaus_enter_as_exact_literals():
    namespace = exec_solver_source({"rhs": None, "crossings": None})
    assert np.array_equal(namespace["D8_A"], D8_A)
    assert np.array_equal(namespace["DP_P"], DP_P)
    assert namespace["advance"].__code__.co_filename == "<blocks.engine.solver source>"
