"""The block library: sources, math, routing, discrete, continuous and LTI blocks, Figure 1's.

Importing this package registers every block type (see :mod:`blocks.library.registry`).
The library knows nothing of YAML.
"""

from blocks.engine.recorder import Recorder
from blocks.library.adaptive_controller import AdaptiveImpedanceController
from blocks.library.arm.two_link_arm import TwoLinkArm
from blocks.library.callable_block import DiscreteCallable, FunctionBlock
from blocks.library.constant import Constant
from blocks.library.delay import UnitDelay
from blocks.library.derivative import Derivative
from blocks.library.gain import Gain
from blocks.library.hold import ZeroOrderHold
from blocks.library.impedance_filter import ImpedanceFilter
from blocks.library.integrator import DiscreteIntegrator
from blocks.library.lambda_filter import LambdaFilter
from blocks.library.lookup_table import LookupTable
from blocks.library.lti import LTI
from blocks.library.mux import Demux, Mux
from blocks.library.noise import Noise
from blocks.library.pid import PID
from blocks.library.product import Product
from blocks.library.registry import block_class, block_types, describe, register
from blocks.library.saturation import Saturation
from blocks.library.sine import Sine
from blocks.library.step import Step
from blocks.library.sum import Sum
from blocks.library.time_function import TimeFunction
from blocks.library.trajectory import Trajectory
from blocks.library.transfer_fcn import TransferFcn

register("recorder")(Recorder)

__all__ = [
    "LTI",
    "PID",
    "AdaptiveImpedanceController",
    "Constant",
    "Demux",
    "Derivative",
    "DiscreteCallable",
    "DiscreteIntegrator",
    "FunctionBlock",
    "Gain",
    "ImpedanceFilter",
    "LambdaFilter",
    "LookupTable",
    "Mux",
    "Noise",
    "Product",
    "Recorder",
    "Saturation",
    "Sine",
    "Step",
    "Sum",
    "TimeFunction",
    "Trajectory",
    "TransferFcn",
    "TwoLinkArm",
    "UnitDelay",
    "ZeroOrderHold",
    "block_class",
    "block_types",
    "describe",
    "register",
]
