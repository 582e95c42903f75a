"""When only the generated loop fails, the message names the block instead of '?'."""

from __future__ import annotations

import pytest

from blocks import Block, Diagram, Simulator
from blocks.errors import BlockFailure
from blocks.library import Gain


class TooWide(Block):
    """Declares one output of width 1 and returns two components (a user's mistake)."""

    def __init__(self):
        super().__init__(outputs={"y": 1}, feedthrough=False)

    def output(self, t, state, inputs):
        return ((1.0, 2.0),)


def test_a_failure_of_the_generated_loop_names_the_block():
    diagram = Diagram()
    diagram.add("wide", TooWide())
    diagram.add("g", Gain(2.0))
    diagram.connect("wide.y", "g.u")
    diagram.record("g.y")
    with pytest.raises(BlockFailure) as info:
        Simulator(diagram, base_step=0.01).run(0.05)
    message = str(info.value)
    assert "'?'" not in message
    assert message.startswith("t = 0 s (tick 0): block 'wide' failed in output(): ValueError: ")
    assert info.value.time == 0.0
