"""The errors of the design loop: a parameter that cannot be differentiated, an optimization
that cannot start.

A mistake in what was asked (a parameter that does not exist, a bound that excludes the
start) is a :class:`DesignError`, a :class:`~blocks.errors.DiagramError` (``blocks tune``
and ``blocks fit`` print it on one line and exit 2); a run whose sensitivities cannot be
had is a :class:`SensitivityError`, a :class:`~blocks.errors.SimulationError` (exit 1).
"""

from __future__ import annotations

from blocks.errors import DiagramError, SimulationError


class DesignError(DiagramError):
    """A parameter, a cost, a constraint or a data file that the design loop cannot use."""


class SensitivityError(SimulationError):
    """The sensitivities of a run cannot be computed: the message says where and why."""
