"""Moving values between the block's port components (floats) and one FMI type of a live FMU.

A :class:`Channel` holds the value references of some variables of one FMI type
(FMI 3.0 arrays count as their number of elements) and a preallocated ctypes
array, and calls the FMU's ``Get<Type>``/``Set<Type>``. Every port component
is a float: an integer variable takes a whole number (within its type's
range), a Boolean 0 or 1; anything else is an :class:`~fmu.errors.FMUValueError`
naming the port, the component and the value. Read values become floats.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from typing import Any

from fmpy.model_description import ModelVariable

from fmu.errors import FMUValueError
from fmu.instance import FMUInstance

_FMI2_TYPES = {
    "Real": (ctypes.c_double, "Real"),
    "Integer": (ctypes.c_int, "Integer"),
    "Enumeration": (ctypes.c_int, "Integer"),
    "Boolean": (ctypes.c_int, "Boolean"),
    "String": (ctypes.c_char_p, "String"),
}
_FMI3_TYPES = {
    "Float64": ctypes.c_double,
    "Float32": ctypes.c_float,
    "Int64": ctypes.c_int64,
    "Int32": ctypes.c_int32,
    "Int16": ctypes.c_int16,
    "Int8": ctypes.c_int8,
    "UInt64": ctypes.c_uint64,
    "UInt32": ctypes.c_uint32,
    "UInt16": ctypes.c_uint16,
    "UInt8": ctypes.c_uint8,
    "Boolean": ctypes.c_bool,
    "String": ctypes.c_char_p,
}
_REAL = frozenset({"Real", "Float64", "Float32"})


def _int_range(ctype) -> tuple[int, int]:
    bits = 8 * ctypes.sizeof(ctype)
    signed = ctype(-1).value < 0
    return (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)


class Channel:
    """Variables of one FMI type, moved together: ``get()`` floats, ``set(values)``.

    Parameters
    ----------
    instance
        The live FMU.
    variables, sizes
        The variables and the number of values each carries (FMI 3.0 arrays).
    components
        For messages: what each value is (``"input port 'n'"``), one per value.
    """

    def __init__(
        self,
        instance: FMUInstance,
        variables: Sequence[ModelVariable],
        sizes: Sequence[int] | None = None,
        components: Sequence[str] | None = None,
    ) -> None:
        kind = variables[0].type
        sizes = list(sizes) if sizes is not None else [1] * len(variables)
        self.kind = kind
        self.n_refs = len(variables)
        self.size = n = sum(sizes)
        self.vrs = (ctypes.c_uint32 * self.n_refs)(*[v.valueReference for v in variables])
        if instance.fmi3:
            name = kind if kind != "Enumeration" else "Int64"
            ctype = _FMI3_TYPES[name]
        else:
            ctype, name = _FMI2_TYPES[kind]
        self.values = (ctype * n)()
        self.real = kind in _REAL
        self.is_string = kind == "String"
        self.components = list(components or [])
        self.variable_names = [
            v.name for v, s in zip(variables, sizes, strict=True) for _ in range(s)
        ]
        self.limits = (
            None if self.real or self.is_string or kind == "Boolean" else _int_range(ctype)
        )
        prefix = "fmi3" if instance.fmi3 else "fmi2"
        self.get_name, self.set_name = f"{prefix}Get{name}", f"{prefix}Set{name}"
        self.get_fn = instance.function(self.get_name)
        self.set_fn = instance.function(self.set_name)
        self._instance = instance

    def set(self, values: Sequence[Any]) -> None:
        """Write ``values`` (one per element, floats from ports or typed start values)."""
        if self.is_string:
            values = [str(v).encode("utf-8") for v in values]
        elif not self.real:
            values = [self._fmi_value(i, v) for i, v in enumerate(values)]
        self.values[:] = values
        inst = self._instance
        args = (inst.component, self.vrs, self.n_refs, self.values)
        status = self.set_fn(*args, self.size) if inst.fmi3 else self.set_fn(*args)
        if status > 1:
            inst.fail(self.set_name, status)

    def get(self) -> list:
        """The variables' current values (floats for numbers and Booleans)."""
        inst = self._instance
        args = (inst.component, self.vrs, self.n_refs, self.values)
        status = self.get_fn(*args, self.size) if inst.fmi3 else self.get_fn(*args)
        if status > 1:
            inst.fail(self.get_name, status)
        if self.real or self.is_string:
            return self.values[:]
        return [float(v) for v in self.values]

    def _fmi_value(self, i: int, value: Any) -> Any:
        """The integer or Boolean that the float ``value`` of element ``i`` stands for."""
        if isinstance(value, bool):
            value = int(value)
        ok = isinstance(value, (int, float)) and math.isfinite(value) and value == int(value)
        if self.kind == "Boolean":
            if ok and value in (0, 1):
                return int(value) if not self._instance.fmi3 else bool(value)
            need = "0 or 1 (a Boolean)"
        else:
            lo, hi = self.limits
            if ok and lo <= value <= hi:
                return int(value)
            need = (
                f"a whole number from {lo} to {hi} ({self.kind})"
                if ok
                else f"a whole number ({self.kind})"
            )
        where = self.components[i] if i < len(self.components) else f"value {i}"
        raise FMUValueError(
            self._instance.label,
            f"{where} = {value!r} is not {need}, as FMU variable {self.variable_names[i]!r} needs",
        )
