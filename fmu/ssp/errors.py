"""Errors of an SSP package: each mistake with its file, archive member, line and the rule broken.

A mistake reads ``figure1.ssp:SystemStructure.ssd:14: ssd:Connection endConnector 'Fa[3]'
is not a connector of component 'arm' (SSP 1.0, 5.3.2 Connections)``. They are
:class:`~blocks.errors.DiagramError`\\ s, so the command line prints them
without a traceback and exits with 2; :class:`SSPFileError` carries all the
mistakes found in one file in ``errors``, which the command line prints one a line.
"""

from __future__ import annotations

from blocks.errors import DiagramError

#: The version of the standard whose rules are cited.
STANDARD = "SSP 1.0"


def problem(where: str, message: str, rule: str | None = None) -> DiagramError:
    """One mistake at ``where`` (``file.ssp:member:line``), citing section ``rule`` if given."""
    text = f"{message} ({STANDARD}, {rule})" if rule else message
    return DiagramError(text, location=where)


class SSPFileError(DiagramError):
    """An SSP package (or one of its files) that cannot be used; ``errors`` lists each mistake."""

    def __init__(self, errors: list[DiagramError]) -> None:
        if not errors:
            raise ValueError("SSPFileError needs at least one error")
        first = str(errors[0])
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        super().__init__(first + more)
        self.errors = list(errors)

    def __str__(self) -> str:
        return self.message


def fail(where: str, message: str, rule: str | None = None) -> SSPFileError:
    """An :class:`SSPFileError` holding the one mistake ``message`` at ``where``."""
    return SSPFileError([problem(where, message, rule)])


class SSPExportError(DiagramError):
    """A diagram that cannot be written as an SSP package (grouping, names, an FMU export)."""
