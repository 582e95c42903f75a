"""The continuous part as generated Python: the python engine's right-hand side.

The same lines as the compiled engine's (:mod:`.continuous_source`), run as
Python with the solver's source bound to them
(:func:`blocks.engine.continuous.interval.bind_interval`): the blocks'
arithmetic straight-line, with no block calls, as the python engine runs a
tick. A division by zero or a guard writes a NaN (as compiled code does), so
the solver stops as at a non-finite value and the interval is integrated again
with the blocks' own functions, which name the fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.engine.trace.array_lines import PythonLines
from blocks.engine.trace.continuous_source import continuous_source
from blocks.engine.trace.continuous_trace import ContinuousPrograms
from blocks.engine.trace.lines import Dialect
from blocks.engine.trace.python_source import python_namespace


@dataclass
class PythonContinuous:
    """The generated interval function and the constants its ``args`` carry."""

    integrate_interval: Any
    #: The scalar constants (Python floats), followed by the constant arrays' elements when
    #: there are any (then all in one float64 array, which the arrays are slices of).
    shared: list[float] | np.ndarray
    source: str


def build_python_continuous(programs: ContinuousPrograms) -> PythonContinuous:
    """Generate and compile the continuous part of a single run as Python."""
    from blocks.engine.trace.python_source import _python_call

    dialect = Dialect(
        call=_python_call,
        record=_no_records,
        divide_guards=True,
        track_block=False,
        arrays=PythonLines,
    )
    generated = continuous_source(programs, dialect, decorator="")
    if generated.constants.member:
        raise ValueError("the python engine runs single runs; members run interpreted")
    from blocks.engine.continuous.interval import bind_interval

    namespace = {**python_namespace(), "np": np, "math": math}
    # Generated above from the traced programs; no diagram text.
    exec(compile(generated.part_functions, "<blocks continuous part>", "exec"), namespace)
    integrate = bind_interval(
        namespace["rhs"], namespace["crossings"], namespace["apply_events"],
        namespace["time_sources"],
    )  # fmt: skip
    shared = (
        generated.constants.packed_shared()
        if generated.constants.arrays
        else list(generated.constants.shared)
    )
    return PythonContinuous(integrate, shared, generated.functions)


def _no_records(*args: Any) -> list[str]:
    raise ValueError("the continuous part records nothing")
