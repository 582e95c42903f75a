"""Backends: what a signal component is in a run.

A single run carries each component of a signal as a Python float; a members
run carries each as a 1-D numpy array with one entry per member, so that N
parameter sets advance in one pass of the interpreted loop (the compiled engine
runs them as N independent runs instead). The math a block computes with is the
same for both, and for traced values: :mod:`blocks.engine.ops`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Backend:
    """The kind of one run: ``members`` is None for a single run, else the member count."""

    name: str
    members: int | None

    def all_finite(self, value: Any) -> bool:
        """Whether ``value`` (a component, or a sum of components) is finite for every member."""
        if self.members is None:
            return math.isfinite(value)
        return bool(np.all(np.isfinite(value)))


SCALAR = Backend("scalar", None)


def member_backend(members: int) -> Backend:
    """The backend of a run with ``members`` parameter sets."""
    if members < 1:
        raise ValueError(f"a members run needs at least one member, got {members}")
    return Backend("members", members)
