"""The block library: sources, math, routing, discrete, continuous and LTI blocks, Figure 1's.

Importing this package registers every block type (see :mod:`blocks.library.registry`).
The library knows nothing of YAML.
"""

from blocks.engine.recorder import Recorder
from blocks.library.absolute import Abs
from blocks.library.adaptive_controller import AdaptiveImpedanceController
from blocks.library.arm.two_link_arm import TwoLinkArm
from blocks.library.backlash import Backlash
from blocks.library.callable_block import DiscreteCallable, FunctionBlock
from blocks.library.chirp import Chirp
from blocks.library.constant import Constant
from blocks.library.dead_zone import DeadZone
from blocks.library.delay import UnitDelay
from blocks.library.derivative import Derivative
from blocks.library.discrete_transfer_fcn import DiscreteTransferFcn
from blocks.library.first_order_hold import FirstOrderHold
from blocks.library.from_file import FromFile
from blocks.library.gain import Gain
from blocks.library.hold import ZeroOrderHold
from blocks.library.impedance_filter import ImpedanceFilter
from blocks.library.integrator import DiscreteIntegrator
from blocks.library.lambda_filter import LambdaFilter
from blocks.library.lookup_2d import Lookup2D
from blocks.library.lookup_table import Lookup1D, LookupTable
from blocks.library.lti import LTI
from blocks.library.math_function import MathFunction
from blocks.library.minmax import Max, Min
from blocks.library.moving_average import MovingAverage
from blocks.library.mux import Demux, Mux
from blocks.library.noise import Noise
from blocks.library.pid import PID
from blocks.library.product import Divide, Product
from blocks.library.pulse import Pulse, Square
from blocks.library.quantizer import Quantizer
from blocks.library.ramp import Ramp
from blocks.library.rate_limiter import RateLimiter
from blocks.library.registry import block_class, block_types, describe, register
from blocks.library.relay import Relay
from blocks.library.saturation import Saturation
from blocks.library.selector import Selector
from blocks.library.sine import Sine
from blocks.library.step import Step
from blocks.library.sum import Sum
from blocks.library.switch import Switch
from blocks.library.time_function import TimeFunction
from blocks.library.trajectory import Trajectory
from blocks.library.transfer_fcn import TransferFcn
from blocks.library.transport_delay import TransportDelay

register("recorder")(Recorder)

__all__ = [
    "LTI",
    "PID",
    "Abs",
    "AdaptiveImpedanceController",
    "Backlash",
    "Chirp",
    "Constant",
    "DeadZone",
    "Demux",
    "Derivative",
    "DiscreteCallable",
    "DiscreteIntegrator",
    "DiscreteTransferFcn",
    "Divide",
    "FirstOrderHold",
    "FromFile",
    "FunctionBlock",
    "Gain",
    "ImpedanceFilter",
    "LambdaFilter",
    "Lookup1D",
    "Lookup2D",
    "LookupTable",
    "MathFunction",
    "Max",
    "Min",
    "MovingAverage",
    "Mux",
    "Noise",
    "Product",
    "Pulse",
    "Quantizer",
    "Ramp",
    "RateLimiter",
    "Recorder",
    "Relay",
    "Saturation",
    "Selector",
    "Sine",
    "Square",
    "Step",
    "Sum",
    "Switch",
    "TimeFunction",
    "Trajectory",
    "TransferFcn",
    "TransportDelay",
    "TwoLinkArm",
    "UnitDelay",
    "ZeroOrderHold",
    "block_class",
    "block_types",
    "describe",
    "register",
]
