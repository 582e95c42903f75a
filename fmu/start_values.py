"""The ``start_values`` of an fmu block, checked against the model description and converted.

Start values are set after instantiation and before initialization, for
variables of causality ``parameter`` (or ``input``). A name may be an array
base (``q0`` for ``q0[1]``, ``q0[2]``) or an FMI 3.0 array variable, given a
list of as many values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from fmpy.model_description import ModelVariable

from fmu.errors import FMUFileError
from fmu.ports import INTEGER_TYPES, REAL_TYPES, VariableIndex

#: A variable and the value(s) to set it to: one value, or a list for an FMI 3.0 array.
StartValue = tuple[ModelVariable, Any]


def resolve_start_values(index: VariableIndex, values: Mapping[str, Any]) -> list[StartValue]:
    """``(variable, value)`` pairs for the start values the user gave, converted to its type.

    A wrong name, causality or type is an :class:`~fmu.errors.FMUFileError`.
    """
    label = index.label
    sizing = {
        id(d.variable): v.name
        for v in index.md.modelVariables
        for d in getattr(v, "dimensions", ())
        if getattr(d, "variable", None) is not None
    }
    pairs = []
    for name, value in values.items():
        if name in index.by_name:
            targets, vals = [index.by_name[name]], [value]
        else:
            elements = index.element_names(name, "parameter")
            vals = list(value) if isinstance(value, (list, tuple)) else None
            if vals is None or len(vals) != len(elements):
                raise FMUFileError(
                    label,
                    f"parameter {name!r} has {len(elements)} elements; give a list of as many",
                )
            targets = [index.by_name[n] for n in elements]
        for var, val in zip(targets, vals, strict=True):
            if var.causality not in ("parameter", "structuralParameter", "input") or (
                var.variability == "constant"
            ):
                raise FMUFileError(
                    label,
                    f"variable {var.name!r} (causality {var.causality}, variability "
                    f"{var.variability}) cannot be given a start value",
                )
            if id(var) in sizing:
                raise FMUFileError(
                    label,
                    f"variable {var.name!r} gives the size of array {sizing[id(var)]!r}; the fmu "
                    "block keeps the size of its start value (its ports are sized from it)",
                )
            pairs.append((var, _convert_all(index, var, val)))
    return pairs


def _convert_all(index: VariableIndex, var: ModelVariable, value: Any) -> Any:
    size = index.size(var)
    if size == 1:
        return convert(var, value, index.label)
    if not isinstance(value, (list, tuple)) or len(value) != size:
        raise FMUFileError(
            index.label, f"array {var.name!r} has {size} elements; give a list of as many"
        )
    return [convert(var, v, index.label) for v in value]


def convert(var: ModelVariable, value: Any, label: str) -> Any:
    """``value`` as the Python type of ``var``'s FMI type; FMUFileError if it does not fit."""
    kind = var.type
    ok = True
    if kind in REAL_TYPES:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        converted = float(value) if ok else None
    elif kind in INTEGER_TYPES or kind == "Enumeration":
        ok = (
            isinstance(value, (int, float))
            and not isinstance(value, bool)
            and math.isfinite(value)
            and value == int(value)
        )
        converted = int(value) if ok else None
    elif kind == "Boolean":
        ok = isinstance(value, (bool, int)) and value in (0, 1)
        converted = bool(value) if ok else None
    elif kind == "String":
        ok = isinstance(value, str)
        converted = value
    else:
        raise FMUFileError(label, f"parameter {var.name!r} has type {kind}, which cannot be set")
    if not ok:
        raise FMUFileError(label, f"parameter {var.name!r} is of type {kind}; {value!r} is not")
    return converted
