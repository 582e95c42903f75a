"""The variables of an exported FMU, and the units they carry, as plain data.

The exporter (:mod:`fmu.export.program_model`) lists :class:`ExportVariable` rows;
:mod:`fmu.export.model_description` writes them as FMI 2.0 or 3.0 XML.
"""

from __future__ import annotations

from dataclasses import dataclass

#: SI base-unit exponents of the units our blocks use (FMI ``BaseUnit`` attributes).
BASE_UNITS: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "m2": {"m": 2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
}


@dataclass(frozen=True)
class ExportVariable:
    """One scalar FMU variable.

    ``kind`` is ``Real`` (Float64 in FMI 3.0), ``Integer`` (Int32) or
    ``Boolean``; ``causality`` input, output or parameter; ``start`` the value
    the binary starts with (None for calculated outputs).
    """

    name: str
    value_reference: int
    causality: str
    kind: str = "Real"
    start: float | int | bool | None = None
    unit: str = ""
    description: str = ""
    #: A parameter that may change between communication steps (else fixed at initialization).
    tunable: bool = False

    @property
    def variability(self) -> str:
        if self.causality == "parameter":
            return "tunable" if self.tunable else "fixed"
        return "continuous" if self.kind == "Real" else "discrete"

    @property
    def initial(self) -> str | None:
        if self.causality == "parameter":
            return "exact"
        if self.causality == "output":
            return "calculated"
        return None


def fmi_unit(unit: str) -> str:
    """Our unit text in FMI/Modelica syntax (``N·s/m`` -> ``N.s/m``, ``m²`` -> ``m2``)."""
    return unit.replace("·", ".").replace("²", "2").replace("³", "3").strip()
