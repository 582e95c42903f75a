"""Driving one block by hand, with no engine: its ``output`` and ``update``, tick by tick."""

from __future__ import annotations

import numpy as np

H = 0.01  # the base step of the library tests' runs, s


def out(block, *inputs, t=0.0, state=None):
    """The block's single output for ``inputs`` (one sequence per port) at ``t``."""
    (y,) = block.output(t, block.initial_state() if state is None else state, list(inputs))
    return np.array(y)


def drive(block, *signals, times=None):
    """Run one block by hand: ``signals[p][k]`` is input port p at hit k; returns y[k]."""
    ticks = len(signals[0]) if signals else len(times)
    times = np.arange(ticks) * H if times is None else times
    state = block.initial_state()
    rows = []
    for k in range(ticks):
        ports = [np.atleast_1d(s[k]).tolist() for s in signals]
        (y,) = block.output(float(times[k]), state, ports)
        rows.append(y)
        state = block.update(float(times[k]), state, ports)
    return np.array(rows)
