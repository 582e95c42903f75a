"""Explicit ODE integrators of the hybrid solver (RK4, Dormand–Prince 5(4), DOP853).

``stepping`` documents ``advance`` and its rules; ``binding`` gives the source
text the compiled engine runs and the Python binding.
"""

from typing import Any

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
    ZENO,
)
from blocks.engine.solver.statuses import METHODS, STATUS_MESSAGES


# The integrator's modules read their tableaus from scipy.integrate (0.4 s to import):
# loaded when a solver is bound, not when the constants are read.
def bind_python(*args: Any, **kwargs: Any) -> Any:
    """See :func:`blocks.engine.solver.binding.bind_python`."""
    from blocks.engine.solver.binding import bind_python as bind

    return bind(*args, **kwargs)


def exec_solver_source(*args: Any, **kwargs: Any) -> Any:
    """See :func:`blocks.engine.solver.binding.exec_solver_source`."""
    from blocks.engine.solver.binding import exec_solver_source as run

    return run(*args, **kwargs)


def solver_source(*args: Any, **kwargs: Any) -> Any:
    """See :func:`blocks.engine.solver.binding.solver_source`."""
    from blocks.engine.solver.binding import solver_source as source

    return source(*args, **kwargs)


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
    "ZENO",
    "bind_python",
    "exec_solver_source",
    "solver_source",
]
