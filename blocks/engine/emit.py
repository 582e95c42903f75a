"""What a block hands the fused fast path: its output and update as lines of Python source.

The fused path (:mod:`blocks.engine.fused`) turns a whole single-rate diagram
into one Python function whose locals are the signal components, so a tick
costs what a hand-written loop costs. A block takes part by defining
``emit(context)``, returning an :class:`Emitted`; a block that does not is
called through its kernels from the fused code, which still works.

Emitted source is built from the block's own templates and from numbers only:
names come from the :class:`EmitContext` (never from a diagram file), numbers
go through :meth:`EmitContext.literal` (finite floats, ``repr``), and objects
such as functions or arrays are bound by :meth:`EmitContext.bind` into the
fused function's namespace. No text of a diagram file is ever placed into the
source.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any


@dataclass
class Emitted:
    """Source lines that compute a block's outputs and its next state.

    ``output`` assigns every name of ``context.outputs``; ``update`` assigns every
    name of ``context.new_state`` and must not assign the current state names.
    """

    output: list[str] = field(default_factory=list)
    update: list[str] = field(default_factory=list)


class EmitContext:
    """The names a block's emitted source reads and writes.

    ``inputs[port]`` and ``outputs[port]`` are the variable names of the
    components of each port; ``state`` the current state components;
    ``new_state`` the names the update assigns; ``t`` the time of the tick (s).
    """

    def __init__(
        self,
        prefix: str,
        inputs: dict[str, list[str]],
        outputs: dict[str, list[str]],
        state: list[str],
        new_state: list[str],
        namespace: dict[str, Any],
    ) -> None:
        self.prefix = prefix
        self.inputs = inputs
        self.outputs = outputs
        self.state = state
        self.new_state = new_state
        self.namespace = namespace
        self.t = "t"
        self._count = 0

    def bind(self, obj: Any, hint: str = "obj") -> str:
        """A name under which ``obj`` is visible to the emitted source."""
        self._count += 1
        name = f"{self.prefix}_{_identifier(hint)}{self._count}"
        self.namespace[name] = obj
        return name

    def temporary(self, hint: str = "tmp") -> str:
        """A fresh local name private to this block."""
        self._count += 1
        return f"{self.prefix}_{_identifier(hint)}{self._count}"

    @staticmethod
    def literal(value: float) -> str:
        """``value`` as Python source: a finite float, exactly (``repr`` round-trips)."""
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"cannot emit the non-finite constant {number!r}")
        return repr(number)

    def all_inputs(self) -> list[str]:
        """Every input component name, ports in declaration order."""
        return [name for names in self.inputs.values() for name in names]

    def all_outputs(self) -> list[str]:
        """Every output component name, ports in declaration order."""
        return [name for names in self.outputs.values() for name in names]


def linear_combination(terms: Iterable[tuple[float, str]], *, keep_zeros: bool = False) -> str:
    """``c1*a + c2*b + ...`` as source, evaluated left to right like ``sum(map(mul, ...))``.

    Coefficients 1 and −1 become plain addition and subtraction (exact in IEEE
    arithmetic); zero coefficients are dropped unless ``keep_zeros``. An empty
    combination is ``0.0``.
    """
    parts: list[str] = []
    for coef, name in terms:
        c = float(coef)
        if c == 0.0 and not keep_zeros:
            continue
        if c in (1.0, -1.0):
            sign, term = ("+" if c > 0 else "-"), name
        else:
            sign, term = "+", f"{EmitContext.literal(c)} * {name}"
        parts.append(f" {sign} {term}" if parts else ("" if sign == "+" else "-") + term)
    return "".join(parts) or "0.0"


def assign(targets: Sequence[str], expressions: Sequence[str]) -> list[str]:
    """One assignment line per target."""
    return [f"{name} = {expr}" for name, expr in zip(targets, expressions, strict=True)]


def _identifier(hint: str) -> str:
    cleaned = "".join(c if c.isalnum() else "_" for c in hint)
    return cleaned if cleaned and cleaned[0].isalpha() else f"n{cleaned}"
