"""Linear analysis of the diagram that is simulated.

* :func:`analyze_lti`: poles, zeros, DC gain, ωn and ζ of an LTI block, as written
  (continuous) and as simulated (discrete), with ``s = ln(z)/T``;
* :func:`linearize_loop`: the closed-loop poles of the sampled loop, from the
  Jacobian of the diagram's tick map around a point of a run (hybrid diagrams
  too: the solver integrates between ticks);
* :func:`linearize_continuous`: the closed-loop poles s of a diagram whose states
  are all continuous, from the exact Jacobian of its traced right-hand side;
  :func:`loop_kind` says which of the two a diagram gets;
* :func:`linearize_blocks`, :func:`trim_blocks`: any block or group of blocks linearized
  from its inputs to its outputs around an operating point (the run at a time, given
  values, or a trim), from the exact Jacobian of its traced program;
* :mod:`blocks.analysis.lti_plots`, :mod:`blocks.analysis.loop_plots`: the figures (PNG);
* :mod:`blocks.analysis.analysis_point`: loop transfers and signal-to-signal transfers.

The package works on Diagram, Block and LTI objects; it knows nothing of YAML.
"""

from blocks.analysis.block_linearization import (
    BlockLinearization,
    linearize_blocks,
    trim_blocks,
)
from blocks.analysis.continuous_linearization import linearize_continuous
from blocks.analysis.continuous_loop import ContinuousLinearization
from blocks.analysis.linearize import linearize_loop
from blocks.analysis.loop_kind import LoopKind, loop_kind
from blocks.analysis.loop_linearization import LoopLinearization
from blocks.analysis.lti_report import LTIReport, analyze_lti
from blocks.analysis.modes import Mode, continuous_mode, discrete_mode, modes
from blocks.analysis.state_vector import StateLayout, layout_for

__all__ = [
    "BlockLinearization",
    "ContinuousLinearization",
    "LTIReport",
    "LoopKind",
    "LoopLinearization",
    "Mode",
    "StateLayout",
    "analyze_lti",
    "continuous_mode",
    "discrete_mode",
    "layout_for",
    "linearize_blocks",
    "linearize_continuous",
    "linearize_loop",
    "loop_kind",
    "modes",
    "trim_blocks",
]
