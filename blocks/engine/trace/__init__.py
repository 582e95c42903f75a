"""Tracing: a block's one definition run on traced values records the program of a tick.

:mod:`~blocks.engine.trace.ir` is the program (straight-line SSA over float64
and bool values, ``select`` for branches), :mod:`~blocks.engine.trace.tracer`
the traced values that record it, :mod:`~blocks.engine.trace.diagram_trace`
traces a whole execution plan, phase by phase, and the generators
:mod:`~blocks.engine.trace.python_source` and :mod:`~blocks.engine.trace.numba_source`
turn the one program into code.
"""
