"""Fixtures of the command-line tests."""

from __future__ import annotations

import gc

import pytest


@pytest.fixture
def signals_to_self():
    """A test that sends this process SIGINT or SIGTERM, with the garbage collector off.

    The handler raises KeyboardInterrupt wherever Python runs it; inside a gc callback
    (hypothesis installs one in the worker) the exception can only be printed, as an
    "Exception ignored in" warning, and the test would see no interrupt (the product
    then stops at the next progress report: test_run_signals checks that on its own).
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
