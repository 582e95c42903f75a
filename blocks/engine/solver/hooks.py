"""Stand-ins for the two functions the integrator source calls but does not define.

The integrator modules import ``rhs`` and ``crossings`` from here so that they
are importable and checkable as ordinary modules; ``binding.solver_source``
drops that import, and whoever runs the source binds the real functions as
globals of its namespace (numba resolves them at compile time). These stand-ins
only document the contract.
"""

import numpy as np


def rhs(t: float, y: np.ndarray, args: object, out: np.ndarray) -> None:
    """Write dy/dt at time ``t`` (s) and state ``y`` into ``out`` (same shape as ``y``).

    ``args`` is whatever the caller passed to ``advance``, unchanged.
    """
    raise NotImplementedError("rhs is bound by the caller of the integrator source")


def crossings(t: float, y: np.ndarray, args: object, out: np.ndarray) -> None:
    """Write the zero-crossing surface values at (``t``, ``y``) into the 1-D ``out``."""
    raise NotImplementedError("crossings is bound by the caller of the integrator source")
