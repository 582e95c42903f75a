"""Shared helpers of the arm-export tests: the native reference run."""

from __future__ import annotations

from blocks.engine import Diagram, Simulator
from blocks.library import Constant, block_class

#: A constant actuator force (N) that moves the arm into the wall within 2 s.
FA = (3.0, 12.0)
SIGNALS = ("q", "qd", "x", "x_dot", "F")


def open_loop(arm, duration: float = 2.0, fa=FA):
    """Results of ``arm`` (a block) driven by the constant force ``fa``, all outputs recorded."""
    d = Diagram()
    d.add("Fa", Constant(list(fa)))
    d.add("arm", arm)
    d.connect("Fa.y", "arm.Fa")
    d.record(*(f"arm.{s}" for s in SIGNALS))
    return Simulator(d).run(duration)


def native_arm(**parameters):
    return block_class("two_link_arm")(**parameters)
