"""LTI systems written in a diagram file: ``tf``, ``ss`` and ``zpk`` literals.

Each literal is a mapping with one of the keys below and an optional ``dt``
(s) for a discrete-time system; it becomes the python-control object that
:class:`blocks.library.lti.LTI` (or any block taking a system) receives::

    {tf: {num: [1], den: [1, 2, 1]}}            # control.tf(num, den)
    {tf: "(s + 2) / (s**2 + 2*s + 1)"}          # an expression in s (z when dt is given)
    {ss: {A: [[0, 1], [-2, -3]], B: [[0], [1]], C: [[1, 0]], D: [[0]]}}
    {zpk: {zeros: [], poles: [-1, -2], gain: 2}}
    {tf: {num: [1, -0.5], den: [1, -0.9]}, dt: 0.01}

The order of a literal (degree of a transfer function, states of a state
space, poles and zeros) is capped at :data:`~blocks.diagram_file.limits.MAX_LTI_ORDER`:
an expression such as ``(s + 1)**100000`` is refused before python-control
computes it (each operation on ``s`` is weighed first), and whatever
python-control raises for a literal becomes a ParameterError at its line.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from blocks.diagram_file.limits import MAX_LTI_ORDER
from blocks.errors import ParameterError
from blocks.expressions import ExpressionError, Guard

FORMS = ("tf", "ss", "zpk")
_FIELDS = {
    "tf": ("num", "den"),
    "ss": ("A", "B", "C", "D"),
    "zpk": ("zeros", "poles", "gain"),
}


class LiteralError(ParameterError):
    """A mistake in an LTI literal; ``where`` is the path inside the literal that it concerns."""

    def __init__(self, message: str, where: tuple = ()) -> None:
        super().__init__(message)
        self.where = where


def is_lti_literal(value: Any) -> bool:
    """A mapping with exactly one of tf/ss/zpk and at most a dt besides."""
    if not isinstance(value, Mapping):
        return False
    forms = [k for k in value if k in FORMS]
    return len(forms) == 1 and set(value) <= {forms[0], "dt"}


def build_system(
    value: Mapping[str, Any],
    number: Callable[[Any, tuple], Any],
    expression: Callable[[str, dict[str, Any], tuple, Guard], Any],
) -> Any:
    """The python-control system of an LTI literal.

    ``number(raw, path)`` turns a YAML value (numbers, expressions, lists) into
    numbers; ``expression(text, extra_names, path, guard)`` evaluates an
    expression with extra names (``s`` or ``z``), calling ``guard`` before each
    operation. Paths are relative to the literal.
    """
    system = _build(value, number, expression)
    order = order_of(system)
    if order > MAX_LTI_ORDER:
        raise ParameterError(f"the system has order {order}, past the cap of {MAX_LTI_ORDER}")
    return system


def _library_errors() -> tuple[type[BaseException], ...]:
    """What python-control (and numpy under it) raise for systems it cannot build."""
    import control
    import numpy as np

    return (
        ValueError,
        TypeError,
        IndexError,
        ArithmeticError,
        RecursionError,
        MemoryError,
        NotImplementedError,
        np.linalg.LinAlgError,
        control.ControlArgument,
        control.ControlDimension,
        control.ControlMIMONotImplemented,
    )


def _build(
    value: Mapping[str, Any],
    number: Callable[[Any, tuple], Any],
    expression: Callable[[str, dict[str, Any], tuple, Guard], Any],
) -> Any:
    import control  # here, not at module level: a file without LTI blocks need not load it

    (form,) = (k for k in value if k in FORMS)
    dt = period(form, number(value["dt"], ("dt",))) if "dt" in value else 0
    body = value[form]
    if form == "tf" and isinstance(body, str):
        var = "z" if dt else "s"
        unit = control.tf([1.0, 0.0], [1.0], dt)  # s, or z at period dt
        try:
            system = expression(body, {var: unit}, (form,), degree_guard)
        except ExpressionError:
            raise
        except _library_errors() as exc:
            raise ParameterError(
                f"tf: {body!r} is not a transfer function of {var}: {exc}"
            ) from exc
        if isinstance(system, (int, float)):
            system = control.tf([float(system)], [1.0], dt)
        if not isinstance(system, control.TransferFunction):
            raise ParameterError(f"tf: {body!r} is not a transfer function of {var}")
        wrong = _not_a_finite_number([system.num, system.den])
        if wrong is not None:
            raise LiteralError(f"tf: {body!r} has a coefficient {wrong!r}, not finite", (form,))
        return system
    if not isinstance(body, Mapping):
        raise ParameterError(f"{form}: write the fields {', '.join(_FIELDS[form])} as a mapping")
    fields = _FIELDS[form]
    unknown = sorted(set(body) - set(fields))
    if unknown:
        raise ParameterError(
            f"{form}: unknown field {unknown[0]!r}; the fields are {', '.join(fields)}"
        )
    missing = [f for f in fields if f not in body]
    if missing:
        raise ParameterError(f"{form}: missing field {missing[0]!r}")
    args = [number(body[f], (form, f)) for f in fields]
    for f, arg in zip(fields, args, strict=True):
        wrong = _not_a_finite_number(arg)
        if wrong is not None:
            raise LiteralError(f"{form}: {f} must be finite numbers, got {wrong!r}", (form, f))
    if form == "zpk":
        for f, roots in zip(fields[:2], args[:2], strict=True):
            if isinstance(roots, list) and len(roots) > MAX_LTI_ORDER:
                raise ParameterError(
                    f"zpk: {len(roots)} {f}, past the cap of {MAX_LTI_ORDER} (the order)"
                )
    try:
        if form == "tf":
            return control.tf(*args, dt)
        if form == "ss":
            return control.ss(*args, dt)
        return control.zpk(*args, dt=dt)
    except ParameterError:
        raise
    except _library_errors() as exc:
        reason = str(exc) or type(exc).__name__
        raise ParameterError(f"{form}: python-control refused the system: {reason}") from exc


def _not_a_finite_number(value: Any) -> Any:
    """The first entry of nested lists (or arrays) that is not a finite number, else None.

    A boolean is not a number here (python-control would read ``true`` as 1, or fail).
    """
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, (list, tuple)):
            stack.extend(reversed(item))
        elif hasattr(item, "dtype") and hasattr(item, "ravel"):  # a numpy array of coefficients
            stack.extend(reversed(item.ravel().tolist()))
        elif not _finite_number(item):
            return item
    return None


def _finite_number(item: Any) -> bool:
    """A finite int or float (a boolean is not one)."""
    number = isinstance(item, (int, float)) and not isinstance(item, bool)
    return number and math.isfinite(item)


def period(form: str, dt: Any) -> float | bool:
    """The ``dt`` of a literal as python-control takes it; LiteralError at the ``dt`` otherwise.

    python-control refuses a negative or infinite dt with a bare ValueError, and
    takes a NaN; neither is a period.
    """
    if dt is True or (_finite_number(dt) and dt >= 0):
        return dt
    raise LiteralError(
        f"{form}: dt must be a positive, finite number of seconds (the period of a discrete "
        f"system), or 0 for a continuous system; got {dt!r}",
        ("dt",),
    )


def degree(value: Any) -> int:
    """The degree of a transfer function (highest of its numerators and denominators); 0 else."""
    import control

    if not isinstance(value, control.TransferFunction):
        return 0
    polys = [p for rows in (value.num, value.den) for row in rows for p in row]
    return max((len(p) - 1 for p in polys), default=0)


def order_of(system: Any) -> int:
    """The order of a python-control system: its states, or its transfer function's degree."""
    import control

    if isinstance(system, control.StateSpace):
        return int(system.nstates)
    return degree(system)


def degree_guard(op: str, left: Any, right: Any) -> None:
    """Refuse an operation on transfer functions whose result would pass the order cap.

    The degrees of a product, a quotient, a sum (over a common denominator)
    add; a power multiplies the degree by its exponent.
    """
    if op == "**":
        n = right if isinstance(right, (int, float)) else math.inf
        exponent = abs(n) if math.isfinite(n) else math.inf
        predicted = degree(left) * exponent if degree(left) else 0
    else:
        predicted = degree(left) + degree(right)
    if predicted > MAX_LTI_ORDER:
        shown = str(int(predicted)) if math.isfinite(predicted) else "infinite"
        raise ExpressionError(
            f"the transfer function would have degree {shown}, past the cap of {MAX_LTI_ORDER}"
        )
