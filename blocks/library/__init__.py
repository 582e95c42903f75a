"""The block library: sources, math, routing, discrete and LTI blocks, the Figure 1 blocks.

Importing this package registers every block type (see :mod:`blocks.library.registry`).
The library knows nothing of YAML.
"""

from blocks.engine.recorder import Recorder
from blocks.library.callable_block import DiscreteCallable, FunctionBlock
from blocks.library.constant import Constant
from blocks.library.delay import UnitDelay
from blocks.library.gain import Gain
from blocks.library.hold import ZeroOrderHold
from blocks.library.lti import LTI
from blocks.library.mux import Demux, Mux
from blocks.library.registry import block_class, block_types, describe, register
from blocks.library.saturation import Saturation
from blocks.library.sine import Sine
from blocks.library.step import Step
from blocks.library.sum import Sum
from blocks.library.time_function import TimeFunction

register("recorder")(Recorder)

__all__ = [
    "LTI",
    "Constant",
    "Demux",
    "DiscreteCallable",
    "FunctionBlock",
    "Gain",
    "Mux",
    "Recorder",
    "Saturation",
    "Sine",
    "Step",
    "Sum",
    "TimeFunction",
    "UnitDelay",
    "ZeroOrderHold",
    "block_class",
    "block_types",
    "describe",
    "register",
]
