"""Rows handed on as the run goes (``Simulator.run(consumers=...)``): each row once, in order,
the same rows a run keeping them records, in every engine; nothing kept in the results."""

from __future__ import annotations

import numpy as np
import pytest

from blocks import Block, Diagram, Members, Simulator
from blocks.engine.record_log import RecordLog
from blocks.errors import SimulationError, StopRequested
from blocks.library import Gain, Sine, UnitDelay

from .helpers import growing


def loop(members: int | None) -> Diagram:
    gain = 3.0 if members is None else Members([1.0 + i for i in range(members)])
    d = Diagram("handed_on")
    d.add("s", Sine(1.0, 2.0))
    d.add("g", Gain(gain))
    d.add("z", UnitDelay())
    d.connect("s.y", "g.u")
    d.connect("g.y", "z.u")
    d.record("z.y", "g.y")
    return d


class Taken:
    """A consumer that keeps what it is handed, block by block."""

    def __init__(self) -> None:
        self.blocks: list[tuple[np.ndarray, np.ndarray]] = []

    def __call__(self, t: np.ndarray, rows: np.ndarray) -> None:
        self.blocks.append((t.copy(), rows.copy()))

    def joined(self) -> tuple[np.ndarray, np.ndarray]:
        t = np.concatenate([t for t, _ in self.blocks])
        rows = np.concatenate([r for _, r in self.blocks], axis=-2)
        return t, rows


@pytest.mark.parametrize(
    ("engine", "members"),
    [("interpreted", None), ("interpreted", 3), ("python", None), ("compiled", None),
     ("compiled", 3)],
)  # fmt: skip
def test_handed_rows_are_the_rows_a_run_keeps(engine, members):
    kept = Simulator(loop(members), base_step=0.01, engine=engine).run(30.0)
    taken = Taken()
    sim = Simulator(loop(members), base_step=0.01, engine=engine, record_block_bytes=2000)
    results = sim.run(30.0, consumers={"recorder": taken})
    t, rows = taken.joined()
    np.testing.assert_array_equal(t, kept.t)
    np.testing.assert_array_equal(rows, np.concatenate([kept["z.y"], kept["g.y"]], axis=-1))
    assert len(taken.blocks) > 1
    assert len(results.t) == 0 and results["z.y"].shape[-2] == 0
    if engine == "compiled":  # no block over the bound (8 bytes a component and member)
        assert all(r.nbytes <= 2000 for _, r in taken.blocks)


class StopAt(Block):
    """Ends the run at its first hit at or after ``when`` (s)."""

    def __init__(self, when: float) -> None:
        self.when = when
        super().__init__(outputs={"y": 1}, feedthrough=False)

    def output(self, t, state, inputs):
        if t >= self.when:
            raise StopRequested("done")
        return ((t,),)


def test_a_stopped_run_hands_on_every_row_before_it_returns():
    def stopping() -> Diagram:
        d = loop(None)
        d.add("stop", StopAt(2.345))
        d.record("stop.y")
        return d

    kept = Simulator(stopping(), base_step=0.01, engine="interpreted").run(5.0)
    taken = Taken()
    results = Simulator(stopping(), base_step=0.01, engine="interpreted").run(
        5.0, consumers={"recorder": taken}
    )
    assert results.status == kept.status == "stopped"
    t, _rows = taken.joined()
    np.testing.assert_array_equal(t, kept.t)


@pytest.mark.parametrize("engine", ["interpreted", "compiled"])
def test_a_failing_run_has_handed_on_the_rows_before_its_fault(engine):
    with pytest.raises(SimulationError) as kept:
        Simulator(growing(), base_step=0.01, engine=engine).run(10.0)
    taken = Taken()
    with pytest.raises(SimulationError) as failed:
        Simulator(growing(), base_step=0.01, engine=engine).run(10.0, consumers={"recorder": taken})
    assert str(failed.value) == str(kept.value)
    t, rows = taken.joined()
    np.testing.assert_array_equal(t, kept.value.results.t)
    np.testing.assert_array_equal(rows[:, :1], kept.value.results["z.y"])


def test_rows_handed_on_from_a_recorder_that_does_not_exist_are_refused():
    with pytest.raises(SimulationError, match="no recorder of .*its recorders: recorder"):
        Simulator(loop(None), base_step=0.01).run(1.0, consumers={"sweep": Taken()})


def test_a_log_streams_or_hands_on_not_both(tmp_path):
    from blocks.engine.results_rows import RowStream

    with pytest.raises(ValueError, match="either streams"):
        RecordLog(stream=RowStream.create(tmp_path, 0, (1,)), consume=Taken())
