"""Turning a YAML value into the Python value a block constructor receives.

Rules (docs/yaml-reference.md, "Values"):

* numbers and booleans are taken as they are; a list is a vector, a list of
  lists a matrix (scalars are passed as they are: the library blocks broadcast
  a scalar where they expect a matrix, ``K: 25`` is 25·I);
* a parameter annotated ``float`` or ``int`` alone (a period, a frequency, a
  width) takes one number, not NaN, not a boolean, not a list; a whole number is
  at most :data:`~blocks.diagram_file.limits.MAX_COUNT` in size (checked before
  the block is built, which allocates vectors of its width);
* a string is an expression over the diagram's parameters, unless the
  parameter is annotated ``str`` (then it is text, e.g. ``signs: "+-"``);
* for a parameter annotated ``Callable``, a string ``package.module:function``
  names a Python function (the one way a diagram runs user code): imported
  when the reader resolves code, else checked as text and replaced by a
  placeholder (:mod:`blocks.diagram_file.code_reference`); any other string is
  an expression of ``t``;
* ``{tf: ...}``, ``{ss: ...}``, ``{zpk: ...}`` are LTI systems
  (:mod:`blocks.diagram_file.lti_literals`); ``{members: [...]}`` gives one
  value per member of a members run.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from blocks.diagram_file.annotations import (
    ANY,
    Annotations,
    element_annotation,
    value_annotation,
    wants_callable,
    wants_file_in_folder,
    wants_file_path,
    wants_integer_only,
    wants_literal_string,
    wants_one_number,
    wants_text_only,
)
from blocks.diagram_file.code_reference import (
    ReferenceProblem,
    UnresolvedCode,
    looks_like_reference,
    parse_reference,
)
from blocks.diagram_file.files_read import module_file
from blocks.diagram_file.hints import Hints
from blocks.diagram_file.limits import MAX_COUNT
from blocks.diagram_file.lti_literals import build_system, is_lti_literal
from blocks.diagram_file.shadowing import with_parameters
from blocks.engine.members import Members
from blocks.errors import DiagramError
from blocks.expressions import ExpressionError, Guard, parse_expression

Path = tuple[Any, ...]


class ValueProblem(Exception):
    """A value that cannot be read, at ``path`` (relative to where reading started)."""

    def __init__(self, message: str, path: Path = ()) -> None:
        super().__init__(message)
        self.message = message
        self.path = path


@dataclass
class Reader:
    """Reads values with the parameters ``env`` in scope.

    ``module:function`` references are imported (relative to ``folder`` first)
    when ``resolve_code`` is true; otherwise they are only checked, listed in
    ``unresolved`` with their paths, and read as :class:`UnresolvedCode`.
    """

    env: dict[str, Any]
    folder: FilePath | None = None
    resolve_code: bool = True
    imported: list[str] = field(default_factory=list)
    unresolved: list[tuple[str, Path]] = field(default_factory=list)
    #: Warnings about values that are not mistakes for sure, with their paths.
    notes: list[tuple[str, Path]] = field(default_factory=list)
    #: The "did you mean" suggestions of undefined names, within the file's budget.
    hints: Hints = field(default_factory=Hints)
    #: Parameters that failed to evaluate: expressions using them fail quietly (no cascade).
    failed: set[str] = field(default_factory=set)
    #: Names that some expression has used (to find parameters nothing uses).
    used: set[str] = field(default_factory=set)
    #: Constants (``tau``, ...) that a parameter of the same name hides from here on.
    shadowed: set[str] = field(default_factory=set)
    #: The files the diagram reads besides itself (:mod:`blocks.diagram_file.files_read`).
    files: list[str] = field(default_factory=list)

    def read(self, raw: Any, annotation: Annotations = ANY, path: Path = ()) -> Any:
        """The constructor value of YAML value ``raw``; ValueProblem with the failing path."""
        value = self._value(raw, annotation, path)
        if wants_one_number(annotation):
            _check_one_number(raw, value, path)
        return value

    def _value(self, raw: Any, annotation: Annotations, path: Path) -> Any:
        if raw is None or isinstance(raw, bool):
            return raw
        if isinstance(raw, (int, float)):
            return self.number(raw, annotation, path)
        if isinstance(raw, str):
            return self.string(raw, annotation, path)
        if isinstance(raw, list):
            inner = element_annotation(annotation)
            return [self.read(v, inner, (*path, i)) for i, v in enumerate(raw)]
        if isinstance(raw, Mapping):
            return self.mapping(raw, annotation, path)
        raise ValueProblem(f"cannot use a {type(raw).__name__} here (dates are not values)", path)

    def number(self, value: float, annotation: Annotations, path: Path) -> Any:
        if wants_text_only(annotation):  # a number written for a text: the block judges its text
            return str(value)
        if wants_integer_only(annotation):
            if isinstance(value, float) and not value.is_integer():
                raise ValueProblem(f"must be a whole number, got {value!r}", path)
            if abs(value) > MAX_COUNT:  # an infinity too
                raise ValueProblem(
                    f"must be a whole number of at most {MAX_COUNT} in size (the cap of a "
                    f"width or a count), got {value:.6g}",
                    path,
                )
            return int(value)
        return value

    def check_in_folder(self, text: str, path: Path) -> None:
        """Refuse a path that is absolute, or that leads out of the diagram's folder (the
        current one without a file) through ``..`` or a symlink, resolved as the file
        system would: a diagram file from elsewhere reads no file outside its own folder."""
        if FilePath(text).is_absolute():
            raise ValueProblem(
                f"{text!r} is an absolute path; a diagram file reads its tables from its own "
                "folder: give a path relative to it",
                path,
            )
        root = (FilePath(self.folder) if self.folder is not None else FilePath()).resolve()
        target = (root / text).resolve()
        if not target.is_relative_to(root):
            raise ValueProblem(
                f"{text!r} leads out of the diagram's folder (to {target}); a diagram file "
                f"reads its tables from its own folder, {root}",
                path,
            )

    def string(self, text: str, annotation: Annotations, path: Path) -> Any:
        if wants_file_in_folder(annotation):
            self.check_in_folder(text, path)
        if wants_callable(annotation):
            if looks_like_reference(text):
                return self.code(text, path)
            return self.function_of_time(text, path)
        if wants_file_path(annotation):
            resolved = self.file_path(text)
            self.files.append(resolved)
            return resolved
        if wants_literal_string(annotation):
            return text
        value = self.expression(text, {}, path)
        is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
        return self.number(value, annotation, path) if is_number else value

    def expression(
        self, text: str, extra: dict[str, Any], path: Path, guard: Guard | None = None
    ) -> Any:
        expression = None
        try:
            expression = with_parameters(parse_expression(text), self.shadowed)
            self.used |= expression.names
            if expression.names & self.failed:
                raise ValueProblem("", path)  # already reported where the parameter is defined
            env = self.env | extra if extra else self.env  # no copy per expression
            return expression.evaluate(env, guard, self.hints.close)
        except ExpressionError as exc:
            message = exc.message
            variable = expression and ({"s", "z"} & expression.names) - set(self.env) - set(extra)
            if variable:  # python-control's habit: a transfer function written as text
                message += f'; a transfer function of {min(variable)} is written {{tf: "{text}"}}'
            raise ValueProblem(message, path) from exc

    def mapping(self, raw: Mapping, annotation: Annotations, path: Path) -> Any:
        if is_lti_literal(raw):
            try:
                return build_system(
                    raw,
                    lambda v, p: self.read(v, ANY, (*path, *p)),
                    lambda text, extra, p, guard: self.expression(text, extra, (*path, *p), guard),
                )
            except DiagramError as exc:
                raise ValueProblem(exc.message, (*path, *getattr(exc, "where", ()))) from exc
        if set(raw) == {"members"}:
            values = raw["members"]
            if not isinstance(values, list) or not values:
                raise ValueProblem("members: give a non-empty list of values", (*path, "members"))
            return Members(
                [self.read(v, annotation, (*path, "members", i)) for i, v in enumerate(values)]
            )
        inner = value_annotation(annotation)
        return {str(k): self.read(v, inner, (*path, k)) for k, v in raw.items()}

    def file_path(self, text: str) -> str:
        """A file-path value as the block opens it (as every tool reads a file that names
        another file: relative to the diagram file's folder)."""
        if self.folder is None or FilePath(text).is_absolute():
            return text
        return os.path.normpath(FilePath(self.folder) / text)

    def function_of_time(self, text: str, path: Path) -> Any:
        try:
            expression = with_parameters(parse_expression(text), self.shadowed)
            self.used |= expression.names
            constants = {
                k: self.env[k]
                for k in expression.names
                if isinstance(self.env.get(k), (int, float))
            }
            return expression.compile(["t"], constants)
        except ExpressionError as exc:
            raise ValueProblem(
                f"{exc.message} (a function here is an expression of t, or a "
                "reference package.module:function to Python code)",
                path,
            ) from exc

    def code(self, text: str, path: Path) -> Any:
        """The function a ``module:function`` reference names, or its placeholder."""
        try:
            reference = parse_reference(text)
            if self.resolve_code:
                function = reference.resolve(self.folder)
                self.imported.append(str(reference))
                self.files += module_file(reference.locate(self.folder))  # imported: nothing runs
                return function
            spec = reference.locate(self.folder)
        except ReferenceProblem as exc:
            raise ValueProblem(exc.message, path) from exc
        self.files += module_file(spec)
        self.unresolved.append((str(reference), path))
        missing = reference.missing_name(spec)
        if missing:
            self.notes.append((missing, path))
        return UnresolvedCode(reference)


def _check_one_number(raw: Any, value: Any, path: Path) -> None:
    """Refuse what is not one number (nor None, nor Members of numbers) for a number parameter."""
    if value is None or isinstance(value, Members):
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        shown = "true" if value is True else "false" if value is False else repr(value)
        written = f" ({raw!r})" if isinstance(raw, str) else ""
        raise ValueProblem(f"must be one number, got {_short(shown)}{written}", path)
    if value != value:
        raise ValueProblem("must be one number, got NaN", path)


def _short(text: str) -> str:
    return text if len(text) <= 60 else text[:57] + "..."
