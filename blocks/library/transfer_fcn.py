"""A continuous SISO transfer function from its coefficients: a continuous ``lti``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from blocks.engine.block import Port
from blocks.errors import ParameterError
from blocks.library.lazy_import import control
from blocks.library.lti import LTI
from blocks.library.registry import register


@register("transfer_fcn")
class TransferFcn(LTI):
    """A continuous transfer function, Y(s) = num(s)/den(s) U(s), integrated by the solver.

    Simulink's Transfer Fcn: ``num`` and ``den`` are the coefficients of the numerator
    and denominator polynomials in s, highest power first (``[1]`` and ``[0.5, 1]`` are
    1/(0.5 s + 1)). It is a continuous ``lti`` of ``control.tf(num, den)``: the states
    that run are those of its realization ``control.ss`` (``continuous_realization``),
    ``system`` keeps the transfer function, and y depends directly on u exactly when the
    function is biproper (deg num = deg den, D ≠ 0). Input ``u``, output ``y``.

    Parameters
    ----------
    num
        Numerator coefficients, highest power of s first (finite numbers, not all 0).
    den
        Denominator coefficients, highest power of s first; the leading one non-zero and
        the degree at least the numerator's (a proper function: an improper one, like
        s, differentiates and cannot be integrated; see ``derivative``).
    x0
        Initial state of the realization; default zeros (the system at rest).
    """

    #: Every transfer_fcn is SISO: its ports, for ``blocks list`` without building one
    #: (building one realizes it with python-control, more than a second to import).
    declared_ports = ((Port("u", 1),), (Port("y", 1),))

    def __init__(
        self,
        num: Any = (1.0,),
        den: Any = (1.0, 1.0),
        x0: Sequence[float] | None = None,
    ) -> None:
        self.num = num
        self.den = den
        n, d = proper_coefficients(
            "transfer_fcn",
            num,
            den,
            "the function is improper (it differentiates) and has no state-space realization",
        )
        super().__init__(control.tf(n, d), method="continuous", x0=x0)


def proper_coefficients(block: str, num: Any, den: Any, improper: str) -> tuple:
    """``num`` and ``den`` as arrays of a proper rational function (leading zeros of ``num``
    dropped); ParameterError naming ``block`` otherwise, saying ``improper`` when the
    numerator's degree is above the denominator's."""
    n = _coefficients(block, "num", num)
    d = _coefficients(block, "den", den)
    if d[0] == 0.0:
        raise ParameterError(
            f"{block}: the leading coefficient of den must be non-zero, got {den!r}"
        )
    if not np.any(n != 0.0):
        raise ParameterError(f"{block}: num is all zeros, got {num!r}")
    n = np.trim_zeros(n, "f")
    if len(n) > len(d):
        raise ParameterError(
            f"{block}: num has degree {len(n) - 1} above den's {len(d) - 1}: {improper}"
        )
    return n, d


def _coefficients(block: str, name: str, value: Any) -> np.ndarray:
    """``value`` as a 1-D array of finite floats; ParameterError naming ``name`` otherwise."""
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError(f"{block}: {name} must be a list of numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError(
            f"{block}: {name} must be a non-empty list of finite numbers, got {value!r}"
        )
    return arr


__all__ = ["TransferFcn"]
