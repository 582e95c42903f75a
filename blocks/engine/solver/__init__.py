"""Explicit ODE integrators of the hybrid solver (RK4, Dormand–Prince 5(4), DOP853).

``stepping`` documents ``advance`` and its rules; ``binding`` gives the source
text the compiled engine runs and the Python binding.
"""

from blocks.engine.solver.binding import bind_python, exec_solver_source, solver_source
from blocks.engine.solver.constants import (
    CROSSED,
    DOP853,
    DOPRI5,
    NOT_FINITE,
    REACHED,
    RK4,
    STEP_TOO_SMALL,
    STIFF,
    TOO_MANY_STEPS,
)
from blocks.engine.solver.statuses import METHODS, STATUS_MESSAGES

__all__ = [
    "CROSSED",
    "DOP853",
    "DOPRI5",
    "METHODS",
    "NOT_FINITE",
    "REACHED",
    "RK4",
    "STATUS_MESSAGES",
    "STEP_TOO_SMALL",
    "STIFF",
    "TOO_MANY_STEPS",
    "bind_python",
    "exec_solver_source",
    "solver_source",
]
