"""What a newcomer sees of a run: a short summary, and a warning when nothing is recorded."""

from __future__ import annotations

import pytest

from blocks import Diagram, Members, Simulator
from blocks.errors import NothingRecordedWarning
from blocks.library import Gain, Sine


def loop(k=2.0, record=True):
    d = Diagram("summary")
    d.add("s", Sine(width=2))
    d.add("g", Gain(k, width=2))
    d.connect("s.y", "g.u")
    if record:
        d.record("s.y", "g.y")
    return d


def test_results_show_signals_and_shapes_not_values():
    text = repr(Simulator(loop(), base_step=0.01).run(1.0))
    assert text.splitlines() == [
        "<Results completed: t = 0 .. 1 s, 101 rows, 2 signals",
        "  s.y: (101, 2)",
        "  g.y: (101, 2)>",
    ]
    members = repr(Simulator(loop(Members([1.0, 3.0])), base_step=0.01).run(0.5))
    assert (
        members.splitlines()[0]
        == "<Results completed: t = 0 .. 0.5 s, 51 rows, 2 members, 2 signals"
    )


def test_a_run_that_records_nothing_warns():
    with pytest.warns(NothingRecordedWarning, match="records no signal"):
        results = Simulator(loop(record=False), base_step=0.01).run(1.0)
    assert results.signals == {}
