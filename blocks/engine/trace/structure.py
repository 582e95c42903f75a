"""Whether two traces of one diagram are one program with other constants.

Two traces have the same structure when their programs have the same nodes (ops,
arguments, shapes, attributes other than constants' values), guards, writes and
phases: then their generated code is the same, and they differ only in the values
of their constants (and initial states). A block parameter that keeps the structure
is a value the program takes as a constant (an FMU parameter, a parameter whose
sensitivity is the derivative with respect to those constants); one that changes it
shapes the program (a branch, a size, a sample time).
"""

from __future__ import annotations

from blocks.engine.trace.diagram_trace import DiagramTrace


def same_structure(a: DiagramTrace, b: DiagramTrace) -> bool:
    """Whether ``a`` and ``b`` differ in their constants' values alone (see the module doc)."""
    if len(a.programs) != len(b.programs) or a.phase_programs != b.phase_programs:
        return False
    if a.startup_programs != b.startup_programs or a.opaque != b.opaque:
        return False
    for pa, pb in zip(a.programs, b.programs, strict=True):
        na, nb = pa.program.nodes, pb.program.nodes
        if len(na) != len(nb):
            return False
        for x, y in zip(na, nb, strict=True):
            if x.op != y.op or x.args != y.args or x.dtype != y.dtype or x.shape != y.shape:
                return False
            if x.op != "const" and x.attr != y.attr:
                return False
        if [(g.node, g.kind) for g in pa.program.guards] != [
            (g.node, g.kind) for g in pb.program.guards
        ]:
            return False
        if (pa.writes, pa.state_writes) != (pb.writes, pb.state_writes):
            return False
        if pa.records != pb.records:
            return False
    return True
