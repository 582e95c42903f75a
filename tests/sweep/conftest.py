"""Fixtures of the store's tests: the PID sweep (tests/sweep/pid_sweep.yaml) planned and run."""

from __future__ import annotations

import pytest

from blocks.sweep.chunk import run_chunk
from blocks.sweep.plan import plan_sweep

from .helpers import PID


@pytest.fixture(scope="module")
def plan():
    """8 members in 4 chunks of 2; the metrics and plant.y (kept) in Zarr chunks of 2."""
    return plan_sweep(PID, duration=1.0, chunk=2, engine="interpreted")


@pytest.fixture(scope="module")
def results(plan):
    """Each chunk of ``plan`` run, by chunk index."""
    return [run_chunk(task) for task in plan.tasks]
