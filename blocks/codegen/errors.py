"""Errors of generating C from a part of a diagram.

:class:`CodegenError` is a diagram error (exit code 2 from the command line): the
part names no block, or a block of it cannot be generated (an opaque Python block,
an FMU, a continuous block, a recorder); ``block`` names the block where there is
one. :class:`SilError` is a software-in-the-loop check that could not run (no C
compiler, a compile failure) or whose generated code stopped.
"""

from __future__ import annotations

from blocks.errors import DiagramError, SimulationError


class CodegenError(DiagramError):
    """A part of a diagram that cannot be generated as C; ``block`` names the block."""


class SilError(SimulationError):
    """The software-in-the-loop check could not compile or run the generated code."""
