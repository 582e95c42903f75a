"""The integrator as one source text (``solver_source``) and its Python binding.

The source text is built from the integrator modules themselves (their
imports dropped, the tableaus rendered as literals), so there is one copy of
the mathematics for the interpreted and the compiled engine. It needs only the
names ``np``, ``math``, ``rhs`` and ``crossings`` (and whatever its decorator
names, e.g. ``numba``) in the namespace it runs in.
"""

import ast
import functools
import inspect
import math
import re
from collections.abc import Callable
from types import ModuleType, SimpleNamespace

import numpy as np

from blocks.engine.solver import (
    constants,
    dense,
    embedded,
    events,
    initial_step,
    rk4,
    rows,
    stepping,
)
from blocks.engine.solver.tableaus import tableau_source

# Modules of the integrator source, in the order their text is concatenated.
SOURCE_MODULES: tuple[ModuleType, ...] = (
    constants,
    rows,
    dense,
    initial_step,
    events,
    rk4,
    embedded,
    stepping,
)

# The globals the source text expects to be given.
SOURCE_GLOBALS: tuple[str, ...] = ("np", "math", "rhs", "crossings")

_HEADER = (
    "# The integrator of blocks.engine.solver, as one source text "
    "(blocks.engine.solver.binding.solver_source).\n"
    "# Needs np, math, rhs(t, y, args, out) and crossings(t, y, args, out) as globals.\n"
)


def _module_body(module: ModuleType) -> str:
    """The source of ``module`` without its import statements."""
    source = inspect.getsource(module)
    dropped: set[int] = set()
    for node in ast.parse(source).body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            dropped.update(range(node.lineno - 1, node.end_lineno or node.lineno))
    lines = source.splitlines()
    kept = [line for k, line in enumerate(lines) if k not in dropped]
    body = re.sub(r"\n{3,}", "\n\n\n", "\n".join(kept).strip("\n"))
    return "# ---- " + module.__name__ + " ----\n" + body + "\n"


@functools.cache
def _plain_source() -> str:
    """The undecorated source text (cached: the modules do not change in a process)."""
    parts = [_HEADER, _module_body(constants), tableau_source()]
    parts += [_module_body(module) for module in SOURCE_MODULES[1:]]
    return "\n\n".join(parts)


def solver_source(decorator: str = "") -> str:
    """The full integrator source text, with ``decorator`` on the line before every ``def``.

    E.g. ``"@numba.njit(nogil=True, error_model='numpy')"``, or "" for plain
    Python. The compiled engine writes ``@njit(...)`` and lets the compile cache's
    loader bind ``njit``, with numba's cache or without
    (:mod:`blocks.engine.trace.numba_module`).
    """
    source = _plain_source()
    if not decorator:
        return source
    lines = source.splitlines()
    defs = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef):
            if node.decorator_list or node.col_offset != 0:
                raise RuntimeError("the integrator source holds only plain top-level functions")
            defs.append(node.lineno - 1)
    for k in sorted(defs, reverse=True):
        lines.insert(k, decorator)
    return "\n".join(lines) + "\n"


def exec_solver_source(names: dict[str, object], decorator: str = "") -> dict[str, object]:
    """Run the source in a fresh namespace holding ``np``, ``math`` and ``names``; return it.

    ``names`` must give ``rhs`` and ``crossings`` (and the decorator's module, if any).
    Run as Python (no decorator), its ``row_sum`` is :func:`sum_in_order`.
    """
    missing = [name for name in ("rhs", "crossings") if name not in names]
    if missing:
        raise ValueError("the integrator source needs " + " and ".join(missing))
    namespace: dict[str, object] = {"np": np, "math": math, **names}
    code = compile(solver_source(decorator), "<blocks.engine.solver source>", "exec")
    exec(code, namespace)
    if not decorator:
        namespace["row_sum"] = sum_in_order
    return namespace


def sum_in_order(x: object) -> float:
    """The entries of ``x`` added one after the other from 0, as the compiled source adds them.

    (numpy's np.sum of a row adds in pairs: the same numbers, another rounding.)
    """
    if np.ndim(x) == 0:
        return x  # type: ignore[return-value]  # a scalar, as numba's np.sum gives it
    flat = np.ravel(x)
    return float(np.cumsum(flat)[-1]) + 0.0 if flat.size else 0.0


Surface = Callable[[float, np.ndarray, object, np.ndarray], None]


def _quiet(
    advance: Callable[..., tuple[int, float, float]],
) -> Callable[..., tuple[int, float, float]]:
    """``advance`` with numpy's floating-point warnings silenced (see ``bind_python``)."""

    def quiet_advance(*arguments: object) -> tuple[int, float, float]:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return advance(*arguments)

    return quiet_advance


def _band_optional(
    advance: Callable[..., tuple[int, float, float]],
) -> Callable[..., tuple[int, float, float]]:
    """``advance`` whose last argument, ``band``, may be left out (no surface masked)."""

    def with_band(*arguments: object) -> tuple[int, float, float]:
        if len(arguments) == 13:
            g = arguments[9]
            arguments = (*arguments, np.zeros(g.shape[0]))  # type: ignore[union-attr]
        return advance(*arguments)

    return with_band


def bind_python(rhs: Surface, crossings: Surface, flatten: bool = True) -> SimpleNamespace:
    """The integrator in plain Python, calling ``rhs`` and ``crossings``.

    Returns a namespace with ``advance`` (the signature of ``stepping.advance``,
    ``band`` optional) and ``functions`` (the source's namespace). ``y`` may have
    any shape, e.g. (n,) or (n, members). With ``flatten`` (the default) it must
    be C-contiguous and the source sees it as one (1, size) row, so that each of
    its row expressions is one numpy operation over all entries; ``rhs`` and
    ``crossings`` still get arrays of ``y``'s shape. Without, the source loops
    over y's first axis (each y[i] a row or a scalar), as the compiled engine does.

    Floating-point warnings (overflow, invalid, divide) are silenced during a
    call, as numba's ``error_model='numpy'`` does: a trial step that overflows
    is an expected event the integrator handles (it retries shorter).
    """
    if not flatten:
        namespace = exec_solver_source({"rhs": rhs, "crossings": crossings})
        return SimpleNamespace(
            advance=_quiet(_band_optional(namespace["advance"])), functions=namespace
        )

    def row_rhs(t: float, y: np.ndarray, args: object, out: np.ndarray) -> None:
        user_args, shape = args
        rhs(t, y.reshape(shape), user_args, out.reshape(shape))

    def row_crossings(t: float, y: np.ndarray, args: object, out: np.ndarray) -> None:
        user_args, shape = args
        crossings(t, y.reshape(shape), user_args, out)

    namespace = exec_solver_source({"rhs": row_rhs, "crossings": row_crossings})
    row_advance = namespace["advance"]

    def advance(
        method: int,
        t0: float,
        t1: float,
        y: np.ndarray,
        h: float,
        args: object,
        rtol: float,
        atol: float,
        max_step: float,
        g: np.ndarray,
        crossed: np.ndarray,
        stats: np.ndarray,
        max_steps: int,
        band: np.ndarray | None = None,
    ) -> tuple[int, float, float]:
        """``stepping.advance`` on y seen as one row (see ``bind_python``).

        Without ``band`` no surface starts masked, and the bands the call sets are dropped.
        """
        if not (isinstance(y, np.ndarray) and y.dtype == np.float64 and y.flags.c_contiguous):
            raise ValueError("y must be a C-contiguous float64 array (it is updated in place)")
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            status, t_end, h_next = row_advance(
                method,
                float(t0),
                float(t1),
                y.reshape(1, y.size),
                float(h),
                (args, y.shape),
                float(rtol),
                float(atol),
                float(max_step),
                g,
                crossed,
                stats,
                max_steps,
                np.zeros(g.shape[0]) if band is None else band,
            )
        return int(status), float(t_end), float(h_next)

    return SimpleNamespace(advance=advance, functions=namespace)
