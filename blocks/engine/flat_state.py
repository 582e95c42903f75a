"""The run state as flat vectors: every block's state, and every output slot, end to end.

The generated tick loops see the states and the held outputs of a run as two
flat vectors (``x`` and ``v`` in their source); the simulator keeps them per
block and per slot. These convert between the two.
"""

from __future__ import annotations

import numpy as np


def flat(parts: list[tuple]) -> list:
    """The components of every part, end to end."""
    return [c for part in parts for c in part]


def unflat(values: list, widths: list[int]) -> list[tuple]:
    """``values`` cut into consecutive tuples of the given widths."""
    out, lo = [], 0
    for w in widths:
        out.append(tuple(values[lo : lo + w]))
        lo += w
    return out


def as_array(parts: list[tuple], members: int, width: int) -> np.ndarray:
    """The parts as a (members, width) float array (a float component broadcasts)."""
    out = np.empty((members, width))
    j = 0
    for part in parts:
        for comp in part:
            out[:, j] = comp
            j += 1
    return out
