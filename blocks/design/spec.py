"""What a diagram file's ``tune:`` and ``fit:`` sections ask for, as read and checked.

Plain values (no numpy, no scipy): the loader reads the sections into these
(:mod:`blocks.diagram_file.design_sections`, every mistake at its line), and
``blocks tune`` / ``blocks fit`` complete them from their flags.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The defaults of the sections' settings.
MAX_ITERATIONS = 40
TOLERANCE = 1e-4
MAX_RUNS = 100
LEVEL = 0.95
TIME = "t"


@dataclass(frozen=True)
class Varied:
    """One parameter a study varies: its name (a file parameter or ``block.param``), its
    bounds (±inf: none), its start (None: its value in the file), and where it was written."""

    name: str
    lower: float = float("-inf")
    upper: float = float("inf")
    start: float | None = None
    where: str = ""


@dataclass(frozen=True)
class TuneSpec:
    """The ``tune:`` section: the parameters and their bounds, the cost, the constraints."""

    parameters: tuple[Varied, ...]
    minimize: str
    subject_to: tuple[str, ...] = ()
    method: str = "SLSQP"
    max_iterations: int = MAX_ITERATIONS
    tolerance: float = TOLERANCE
    duration: float | None = None


@dataclass(frozen=True)
class FitSpec:
    """The ``fit:`` section: the parameters, which signal components match which data columns,
    the data file (its path as the file's folder makes it), and the settings."""

    parameters: tuple[Varied, ...]
    signals: tuple[tuple[str, str], ...]
    data: str | None = None
    time: str = TIME
    level: float = LEVEL
    max_runs: int = MAX_RUNS
    duration: float | None = None
