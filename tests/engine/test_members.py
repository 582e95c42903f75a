"""A run of N members gives what N single runs give."""

import control
import numpy as np

from blocks import Diagram, Members, Simulator
from blocks.library import LTI, Constant, Gain, Saturation, Sum, UnitDelay


def loop(gain, reference, initial) -> Diagram:
    """A discrete loop with a saturation, a delay, a gain and an LTI plant."""
    d = Diagram()
    d.add("ref", Constant(reference))
    d.add("err", Sum("+-", width=2))
    d.add("ctrl", Gain(gain, width=2))
    d.add("sat", Saturation(-0.8, 0.8, width=2))
    d.add("plant", LTI(control.ss(-np.eye(2), np.eye(2), np.eye(2), 0), dt=0.01))
    d.add("z", UnitDelay(width=2, initial=initial))
    d.connect("ref.y", "err.u1")
    d.connect("z.y", "err.u2")
    d.connect("err.y", "ctrl.u")
    d.connect("ctrl.y", "sat.u")
    d.connect("sat.y", "plant.u")
    d.connect("plant.y", "z.u")
    d.record("plant.y", "sat.y")
    return d


GAINS = [0.5, 3.0, 12.0]
REFS = [[1.0, -1.0], [0.2, 0.4], [2.0, 0.0]]
INITS = [[0.0, 0.0], [0.1, -0.1], [1.0, 1.0]]


def test_members_run_equals_single_runs_bit_for_bit():
    batch = Simulator(loop(Members(GAINS), Members(REFS), Members(INITS))).run(2.0)
    assert batch.members == 3
    for i in range(3):
        single = Simulator(loop(GAINS[i], REFS[i], INITS[i])).run(2.0)
        for name in ("plant.y", "sat.y"):
            assert batch[name].shape == (3, *single[name].shape)
            assert np.array_equal(batch[name][i], single[name]), (i, name)
        assert np.array_equal(batch.member(i).t, single.t)


def test_shared_parameters_broadcast_over_members():
    batch = Simulator(loop(Members(GAINS), [1.0, 1.0], 0.0)).run(0.5)
    single = Simulator(loop(GAINS[1], [1.0, 1.0], 0.0)).run(0.5)
    assert np.array_equal(batch["plant.y"][1], single["plant.y"])


def test_member_count_can_be_asked_for_with_shared_parameters():
    batch = Simulator(loop(2.0, [1.0, 1.0], 0.0), members=4).run(0.2)
    assert batch["plant.y"].shape[0] == 4
    assert np.all(batch["plant.y"] == batch["plant.y"][0])


def test_saturation_limits_per_member():
    from blocks.library import Saturation, Sine

    def clipped(lower, upper) -> Diagram:
        d = Diagram()
        d.add("s", Sine(amplitude=2.0))
        d.add("sat", Saturation(lower, upper))
        d.connect("s.y", "sat.u")
        d.record("sat.y")
        return d

    batch = Simulator(clipped(Members([-1.0, -0.5]), Members([0.5, 1.5])), base_step=0.01).run(1.0)
    for i, (lo, hi) in enumerate([(-1.0, 0.5), (-0.5, 1.5)]):
        single = Simulator(clipped(lo, hi), base_step=0.01).run(1.0)
        assert np.array_equal(batch["sat.y"][i], single["sat.y"])
