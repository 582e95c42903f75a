"""The operations a generated step runs, counted from the traced programs.

Each live node of a tick program (one that an output, a new state or a guard
needs; :func:`blocks.engine.trace.lines.live_nodes`) that is not a leaf is one
operation of the C: an arithmetic operation (``+ - * /``, negation, ``%``,
``//``, ``pow``), a comparison or logic (``< == && !``, a bool as 0/1, a select)
or a libm call (``sin``, ``sqrt``, ``atan2``). Each step also checks its guards
and that every new value is finite. Per step means per base tick: the mean over
the hyperperiod's phases, and the heaviest tick.
"""

from __future__ import annotations

from dataclasses import dataclass

from blocks.engine.trace.diagram_trace import DiagramTrace
from blocks.engine.trace.ir import ARITHMETIC
from blocks.engine.trace.lines import live_nodes

_LEAVES = frozenset({"const", "time", "state", "held", "arg"})
_ARITHMETIC = frozenset({*ARITHMETIC, "neg"})


@dataclass(frozen=True)
class ProgramOperations:
    """The operations of one tick program, by kind."""

    arithmetic: int
    logic: int
    calls: int
    checks: int

    @property
    def total(self) -> int:
        """Every operation, checks included."""
        return self.arithmetic + self.logic + self.calls + self.checks


@dataclass(frozen=True)
class StepOperations:
    """Operations per step: ``mean`` over the hyperperiod's phases, ``most`` at any tick,
    and ``heaviest`` the program of that tick, by kind."""

    mean: float
    most: int
    heaviest: ProgramOperations
    programs: tuple[ProgramOperations, ...]


def program_operations(trace: DiagramTrace) -> list[ProgramOperations]:
    """The operations of each tick program of ``trace``, in program order."""
    found = []
    for tick in trace.programs:
        nodes = tick.program.nodes
        live = live_nodes(tick, divide_guards=True)
        counts = {"a": 0, "l": 0, "c": 0}
        for node, needed in zip(nodes, live, strict=True):
            if not needed or node.op in _LEAVES:
                continue
            kind = "c" if node.op == "call" else "a" if node.op in _ARITHMETIC else "l"
            counts[kind] += 1
        checks = len(tick.program.guards) + len(tick.checked)
        found.append(ProgramOperations(counts["a"], counts["l"], counts["c"], checks))
    return found


def step_operations(trace: DiagramTrace) -> StepOperations:
    """Operations per base tick of the traced part (see the module doc)."""
    programs = program_operations(trace)
    phases = [programs[p].total for p in trace.phase_programs]
    used = sorted({*trace.phase_programs, *trace.startup_programs})
    heaviest = max(used, key=lambda p: programs[p].total)
    return StepOperations(
        mean=sum(phases) / len(phases),
        most=programs[heaviest].total,
        heaviest=programs[heaviest],
        programs=tuple(programs),
    )
