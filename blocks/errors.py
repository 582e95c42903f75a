"""The error hierarchy of blocks.

Every error a user can cause derives from :class:`BlocksError`, so that the
command line can print it without a traceback and choose the exit code:
:class:`DiagramError` (a diagram that cannot be built: exit 2) and
:class:`SimulationError` (a run that failed: exit 1). Each subclasses a
built-in as well (``ValueError``, ``RuntimeError``), so code that catches the
built-ins keeps working.
"""

from __future__ import annotations

from typing import Any


class BlocksError(Exception):
    """Base of every error that blocks raises for a user mistake or a failed run."""


class DiagramError(BlocksError, ValueError):
    """A diagram, a block or a connection is ill-formed.

    ``block`` and ``port`` name what the error concerns, where there is one;
    ``location`` is set by front ends that know a file position
    (``"file.yaml:12:5"``).
    """

    def __init__(
        self,
        message: str,
        *,
        block: str | None = None,
        port: str | None = None,
        location: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.block = block
        self.port = port
        self.location = location

    def __str__(self) -> str:
        if self.location:
            return f"{self.location}: {self.message}"
        return self.message


class ParameterError(DiagramError):
    """A block parameter is missing, ill-typed or out of range.

    ``parameter`` names the constructor parameter it concerns, where the message alone
    does not (a front end reports the error at that parameter's value).
    """

    def __init__(self, message: str, *, parameter: str | None = None, **where: Any) -> None:
        super().__init__(message, **where)  # block, port, location: as DiagramError
        self.parameter = parameter


class UnknownParameterError(ParameterError, TypeError):
    """A block constructor was given a keyword it does not take.

    A TypeError too, as Python's own error for an unexpected keyword is, so that code
    catching that keeps working. ``parameter`` is the keyword given; ``suggestion`` the
    closest parameter of the block (None when none is close); ``parameters`` all of them.
    """

    def __init__(
        self,
        message: str,
        *,
        parameter: str,
        suggestion: str | None,
        parameters: tuple[str, ...],
    ) -> None:
        super().__init__(message, parameter=parameter)
        self.suggestion = suggestion
        self.parameters = parameters


class WiringError(DiagramError):
    """A connection names an unknown port, mismatches widths, or drives a port twice."""


class UnconnectedInputsError(WiringError):
    """Inputs that no connection drives; ``inputs`` lists every one as ``(block, port)``.

    ``block`` and ``port`` are the first of them; the message names them all.
    """

    def __init__(self, message: str, *, inputs: list[tuple[str, str]]) -> None:
        block, port = inputs[0]
        super().__init__(message, block=block, port=port)
        self.inputs = inputs


class AlgebraicLoopError(DiagramError):
    """The diagram has a cycle of direct-feedthrough ports.

    ``cycle`` lists the ``block.port`` names of the loop in signal order.
    """

    def __init__(self, message: str, *, cycle: list[str]) -> None:
        super().__init__(message)
        self.cycle = cycle


class SampleTimeError(DiagramError):
    """A sample time is not a whole multiple of the base step, or not positive."""


class SimulationError(BlocksError, RuntimeError):
    """A run stopped before its end.

    ``time`` (s) and ``block``/``port`` say where; ``results`` holds what was
    computed up to that tick, so that nothing is lost.
    """

    def __init__(
        self,
        message: str,
        *,
        time: float | None = None,
        block: str | None = None,
        port: str | None = None,
        results: Any = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.time = time
        self.block = block
        self.port = port
        self.results = results

    def __str__(self) -> str:
        return self.message


class StopRequested(BlocksError):
    """Raised by a block to end the run normally at the current tick (not a failure).

    An FMU that asks to terminate the simulation (FMI 2 ``fmi2Terminated``, FMI 3
    ``terminateSimulation``) raises it from its update: the rows up to and including
    this tick are kept, the run's status is ``"stopped"`` and ``reason`` goes into
    the results' metadata.
    """

    def __init__(self, reason: str, *, block: str | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.block = block


class NonFiniteError(SimulationError):
    """A block produced a NaN or an infinity."""


class BlockFailure(SimulationError):
    """A block raised an exception while the run was computing it."""


class SingularConfigurationError(BlocksError, ArithmeticError):
    """A block reached a configuration where its model is undefined (e.g. a singular Jacobian).

    Raised by a block's kernel; the simulator reports it as a :class:`BlockFailure`
    naming the block and the time.
    """


class NothingRecordedWarning(UserWarning):
    """A run of a diagram that records no signal: it computes and keeps nothing."""
