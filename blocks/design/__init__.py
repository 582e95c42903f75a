"""The design loop: sensitivities of a run to its parameters, tuning, and fitting to data.

* :func:`sensitivities` / :class:`Sensitivities`: every recorded signal and its exact
  derivatives with respect to chosen parameters, from the traced tick programs in
  forward mode (:mod:`blocks.design.sensitivity`);
"""

from blocks.design.errors import DesignError, SensitivityError
from blocks.design.parameters import Parameter, Target, block_parameter
from blocks.design.sensitivity import Sensitivities, SensitivityResults, sensitivities

__all__ = [
    "DesignError",
    "Parameter",
    "Sensitivities",
    "SensitivityError",
    "SensitivityResults",
    "Target",
    "block_parameter",
    "sensitivities",
]
