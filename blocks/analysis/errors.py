"""The errors of the analyses: a part of a diagram that cannot be linearized, a trim that fails.

Both are user-facing mistakes or findings (``blocks analyze`` prints them on
one line and exits 2), never a program fault.
"""

from __future__ import annotations

from blocks.errors import BlocksError, DiagramError


class LinearizationError(DiagramError):
    """A block or a group of blocks that cannot be linearized: the message names it and why
    (it runs code that is not traced, it mixes rates, an op has no derivative there)."""


class TrimError(BlocksError, ValueError):
    """A trim that found no operating point: it did not converge, or its targets are wrong.

    ``residual`` is the largest remaining residual (NaN when the trim did not run).
    """

    def __init__(self, message: str, residual: float = float("nan")) -> None:
        super().__init__(message)
        self.residual = residual
