"""Continuous time in a diagram: which blocks the solver integrates, and how, between ticks.

Ticks are the major steps (Simulink's hybrid semantics): at a tick every block
that hits computes its outputs, the recorders log, the discrete blocks update;
then the solver integrates every continuous state of the diagram together up to
the next tick, the discrete outputs held. Between ticks only the *continuous
part* runs, at the solver's minor steps: the continuous blocks and the stateless
blocks without a sample time that feed them (sources, sums, gains). Its steps
end at a tick only where what it reads may change there (:mod:`.carry`).
"""

from blocks.engine.continuous.options import SOLVER_METHODS, SolverOptions
from blocks.engine.continuous.part import ContinuousPart, continuous_part

__all__ = ["SOLVER_METHODS", "ContinuousPart", "SolverOptions", "continuous_part"]
