"""LTI systems written in a diagram file: ``tf``, ``ss`` and ``zpk`` literals.

Each literal is a mapping with one of the keys below and an optional ``dt``
(s) for a discrete-time system; it becomes the python-control object that
:class:`blocks.library.lti.LTI` (or any block taking a system) receives::

    {tf: {num: [1], den: [1, 2, 1]}}            # control.tf(num, den)
    {tf: "(s + 2) / (s**2 + 2*s + 1)"}          # an expression in s (z when dt is given)
    {ss: {A: [[0, 1], [-2, -3]], B: [[0], [1]], C: [[1, 0]], D: [[0]]}}
    {zpk: {zeros: [], poles: [-1, -2], gain: 2}}
    {tf: {num: [1, -0.5], den: [1, -0.9]}, dt: 0.01}
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from blocks.errors import ParameterError

FORMS = ("tf", "ss", "zpk")
_FIELDS = {
    "tf": ("num", "den"),
    "ss": ("A", "B", "C", "D"),
    "zpk": ("zeros", "poles", "gain"),
}


def is_lti_literal(value: Any) -> bool:
    """A mapping with exactly one of tf/ss/zpk and at most a dt besides."""
    if not isinstance(value, Mapping):
        return False
    forms = [k for k in value if k in FORMS]
    return len(forms) == 1 and set(value) <= {forms[0], "dt"}


def build_system(
    value: Mapping[str, Any],
    number: Callable[[Any, tuple], Any],
    expression: Callable[[str, dict[str, Any], tuple], Any],
) -> Any:
    """The python-control system of an LTI literal.

    ``number(raw, path)`` turns a YAML value (numbers, expressions, lists) into
    numbers; ``expression(text, extra_names, path)`` evaluates an expression
    with extra names (``s`` or ``z``). Paths are relative to the literal.
    """
    import control  # here, not at module level: a file without LTI blocks need not load it

    (form,) = (k for k in value if k in FORMS)
    dt = number(value["dt"], ("dt",)) if "dt" in value else 0
    body = value[form]
    if form == "tf" and isinstance(body, str):
        var = "z" if dt else "s"
        unit = control.tf([1.0, 0.0], [1.0], dt)  # s, or z at period dt
        try:
            system = expression(body, {var: unit}, (form,))
        except (TypeError, ValueError, ArithmeticError, control.ControlArgument) as exc:
            raise ParameterError(
                f"tf: {body!r} is not a transfer function of {var}: {exc}"
            ) from exc
        if isinstance(system, (int, float)):
            system = control.tf([float(system)], [1.0], dt)
        if not isinstance(system, control.TransferFunction):
            raise ParameterError(f"tf: {body!r} is not a transfer function of {var}")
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
    try:
        if form == "tf":
            return control.tf(*args, dt)
        if form == "ss":
            return control.ss(*args, dt)
        return control.zpk(*args, dt=dt)
    except (ValueError, TypeError, IndexError, ArithmeticError, control.ControlArgument) as exc:
        raise ParameterError(f"{form}: python-control refused the system: {exc}") from exc
