"""Errors of the FMU package; each names the FMU file, and the FMI call where there is one.

:class:`FMUFileError` is a diagram error (the FMU cannot be used: unsafe archive,
invalid model description, missing binary, unknown variable); :class:`FMUError`
is a simulation error (an FMI call failed during a run). Both reach the command
line as a one-line message, without a traceback.
"""

from __future__ import annotations

from blocks.errors import DiagramError, SimulationError

#: Labels of the FMI status codes 0..5 (identical in FMI 2.0 and 3.0).
STATUS_LABELS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


def status_label(status: int) -> str:
    """``'Error (3)'`` for status 3; illegal codes are named as such."""
    if 0 <= status < len(STATUS_LABELS):
        return f"{STATUS_LABELS[status]} ({status})"
    return f"illegal status code {status}"


class FMUFileError(DiagramError):
    """An FMU that cannot be used as given: archive, model description, binary or variables.

    ``fmu`` is the path of the FMU file.
    """

    def __init__(self, fmu: str, message: str, *, block: str | None = None) -> None:
        super().__init__(f"FMU {fmu}: {message}", block=block)
        self.fmu = fmu


class FMUError(SimulationError):
    """An FMI call failed (bad status, NULL instance) while the FMU ran.

    ``fmu`` is the FMU file, ``call`` the FMI function (``fmi2DoStep``),
    ``status`` the status code returned (None for a NULL instance), and
    ``log`` the FMU's last log messages.
    """

    def __init__(
        self,
        fmu: str,
        call: str,
        detail: str,
        *,
        status: int | None = None,
        log: tuple[str, ...] = (),
        time: float | None = None,
    ) -> None:
        text = f"FMU {fmu}: {call} {detail}"
        if log:
            text += "; the FMU logged: " + " | ".join(log)
        super().__init__(text, time=time)
        self.fmu = fmu
        self.call = call
        self.status = status
        self.log = log


class FMUValueError(SimulationError):
    """A port value the FMU variable behind it cannot take (2.5 for an Integer, 3 for a Boolean).

    Raised during a run; the simulator adds the block's name and the time.
    """

    def __init__(self, fmu: str, message: str) -> None:
        super().__init__(f"FMU {fmu}: {message}")
        self.fmu = fmu


class FMUCrashError(SimulationError):
    """The child process of an isolated FMU died, stopped answering, or was stopped.

    ``call`` is the block function that was waiting (``output``, ``update``, ``start``).
    """

    def __init__(self, fmu: str, call: str, message: str) -> None:
        super().__init__(f"FMU {fmu}: {message}")
        self.fmu = fmu
        self.call = call


class FMUProtocolError(FMUCrashError):
    """The child process of an isolated FMU sent something that is not a valid answer.

    The FMU's native code runs there and may write anything to the parent's
    socket: bytes that are no message, a kind the call does not expect, the
    wrong count of values, an error of a class it may not send. Nothing of it
    is used; the child is killed, as for a crash.
    """


class FMUExportError(DiagramError):
    """A block cannot be exported as an FMU (unknown block, no native model, compiler failure)."""


class FMUSolverError(SimulationError):
    """The host's integration of a model-exchange FMU stopped (not finite, stiff, no progress).

    ``fmu`` is the FMU file (the message names the integration method too),
    ``status`` the solver's status code
    (:mod:`blocks.engine.solver`: STEP_TOO_SMALL -1, STIFF -2, NOT_FINITE -3,
    TOO_MANY_STEPS -4); the message says the time where it stopped. Kept here so
    that an isolated block's child process sends it back as this class.
    """

    def __init__(self, fmu: str, status: int, message: str, *, time: float | None = None) -> None:
        super().__init__(f"FMU {fmu}: {message}", time=time)
        self.fmu = fmu
        self.status = status
