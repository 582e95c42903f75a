"""Collecting the mistakes of a diagram file, each at its position, to report them all at once."""

from __future__ import annotations

from blocks.diagram_file.hints import Hints
from blocks.diagram_file.locate import Mark, Source
from blocks.errors import DiagramError


class DiagramFileError(DiagramError):
    """One or more mistakes in a diagram file; ``errors`` lists them, each with its location.

    ``str()`` gives one ``FILE:LINE:COLUMN: message`` line per mistake.
    """

    def __init__(self, errors: list[DiagramError]) -> None:
        first = errors[0]
        super().__init__(first.message, block=first.block, port=first.port, location=first.location)
        self.errors = errors

    def __str__(self) -> str:
        return "\n".join(DiagramError.__str__(e) for e in self.errors)


class Problems:
    """The mistakes found so far in one file, and the budget of its suggestions (``hints``)."""

    def __init__(self, source: Source, hints: Hints | None = None) -> None:
        self.source = source
        self.errors: list[DiagramError] = []
        self.hints = hints or Hints()

    def add(
        self,
        message: str,
        where: Mark | tuple,
        *,
        block: str | None = None,
        port: str | None = None,
        key: bool = False,
        cls: type[DiagramError] = DiagramError,
    ) -> None:
        """Record ``message`` at a mark, or at the value (``key``: the key) of a path."""
        if not message:
            return
        if isinstance(where, Mark):
            mark = where
        else:
            mark = self.source.key_at(where) if key else self.source.at(where)
        error = cls(message, block=block, port=port, location=str(mark))
        self.errors.append(error)

    def extend(self, errors: list[DiagramError]) -> None:
        self.errors.extend(errors)

    def raise_if_any(self) -> None:
        if self.errors:
            raise DiagramFileError(list(self.errors))

    def __bool__(self) -> bool:
        return bool(self.errors)
