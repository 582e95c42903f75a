"""Collecting the mistakes of a diagram file, each at its position, to report them all at once."""

from __future__ import annotations

from blocks.diagram_file.hints import Hints
from blocks.diagram_file.locate import Mark, Region, Source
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
    """The mistakes found so far in one file, and the budget of its suggestions (``hints``).

    A subsystem's body is read with a :meth:`scoped` child: its paths are the body's
    (``source`` a :class:`~blocks.diagram_file.locate.Region` or another file), every
    message it adds ends with ``context`` (where the subsystem is included), and the
    mistakes go into the one list of the whole load.
    """

    def __init__(
        self,
        source: Source | Region,
        hints: Hints | None = None,
        *,
        errors: list[DiagramError] | None = None,
        context: str = "",
        seen: set[tuple[str, str]] | None = None,
    ) -> None:
        self.source = source
        self.errors: list[DiagramError] = errors if errors is not None else []
        self.hints = hints or Hints()
        self.context = context
        #: The mistakes said in a subsystem, without their chain: a file used by many
        #: instances reports the same mistake once (with the first instance's chain).
        self.seen = seen if seen is not None else set()

    def scoped(self, source: Source | Region, context: str) -> Problems:
        """The problems of a body read at ``source``, its messages ending with ``context``."""
        return Problems(source, self.hints, errors=self.errors, context=context, seen=self.seen)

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
        if self.context:
            if (str(mark), message) in self.seen:
                return
            self.seen.add((str(mark), message))
        error = cls(message + self.context, block=block, port=port, location=str(mark))
        self.errors.append(error)

    def extend(self, errors: list[DiagramError]) -> None:
        self.errors.extend(errors)

    def raise_if_any(self) -> None:
        if self.errors:
            raise DiagramFileError(list(self.errors))

    def __bool__(self) -> bool:
        return bool(self.errors)
