"""Parameter checks shared by the small blocks: counts, optional periods, finite vectors.

Each raises :class:`~blocks.errors.ParameterError` naming the block and the parameter.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.errors import ParameterError
from blocks.library.integrator import check_period, vector


def check_count(
    block: str, name: str, value: Any, lowest: int = 1, highest: int | None = None
) -> int:
    """``value`` as a whole number in [lowest, highest]; ParameterError otherwise."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{block}: {name} must be a whole number, got {value!r}")
    if value < lowest or (highest is not None and value > highest):
        top = "" if highest is None else f" and at most {highest}"
        raise ParameterError(f"{block}: {name} must be at least {lowest}{top}, got {value!r}")
    return int(value)


def optional_period(block: str, dt: Any) -> float | None:
    """A sample period in s, or None (the block runs at every base step)."""
    return None if dt is None else check_period(block, dt)


def finite_vector(block: str, name: str, value: Any, width: int) -> tuple[Any, ...]:
    """``vector`` of ``width`` components, each finite in every member."""
    result = vector(block, name, value, width)
    if not all(np.all(np.isfinite(c)) for c in result):
        raise ParameterError(f"{block}: {name} must be finite, got {value!r}")
    return result


def finite_number(block: str, name: str, value: Any) -> float:
    """``value`` as a finite float (sources' amplitudes, times and frequencies)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{block}: {name} must be a number, got {value!r}") from None
    if not np.isfinite(number):
        raise ParameterError(f"{block}: {name} must be finite, got {value!r}")
    return number
