"""The engine: blocks, diagrams, the scheduler and the simulator. It knows no robots and no YAML."""

from blocks.engine.backend import SCALAR, Backend, member_backend
from blocks.engine.block import Block, Port, SampleTime
from blocks.engine.diagram import Connection, Diagram, Endpoint, parse_endpoint
from blocks.engine.members import Members
from blocks.engine.recorder import Recorder
from blocks.engine.results import Results
from blocks.engine.schedule import ExecutionPlan, compile_plan
from blocks.engine.simulator import RunState, Simulator

__all__ = [
    "SCALAR",
    "Backend",
    "Block",
    "Connection",
    "Diagram",
    "Endpoint",
    "ExecutionPlan",
    "Members",
    "Port",
    "Recorder",
    "Results",
    "RunState",
    "SampleTime",
    "Simulator",
    "compile_plan",
    "member_backend",
    "parse_endpoint",
]
