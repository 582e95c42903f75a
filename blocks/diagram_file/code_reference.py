"""References to Python code in a diagram file, ``package.module:function``.

A reference is the one way a diagram file runs user code, so it is handled in
two steps. Loading only reads it as text (:func:`parse_reference`): a dotted
module path and one public module-level name; no attribute walks
(``os:__class__.__subclasses__``), no dunders, no private names. Importing the
module, which runs its top level, happens only when the diagram is built to
run (:meth:`CodeReference.resolve`). ``blocks check`` and ``blocks show`` put an
:class:`UnresolvedCode` placeholder in its place: a callable that stands for
the function so that the block is built with the ports the file declares, and
that refuses to be called. :meth:`CodeReference.locate` finds the module
without importing it, and :meth:`CodeReference.missing_name` reads its source
(:mod:`blocks.diagram_file.static_names`) for the function.
"""

from __future__ import annotations

import difflib
import importlib
import importlib.machinery
import importlib.util
import keyword
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from importlib.machinery import ModuleSpec
from pathlib import Path
from typing import Any

from blocks.diagram_file.static_names import module_names
from blocks.errors import BlocksError


class ReferenceProblem(Exception):
    """A reference that is malformed, names no module or no function: ``message`` says why."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class CodeNotImported(BlocksError, RuntimeError):
    """A placeholder was called: the diagram was loaded without importing its code."""


def looks_like_reference(text: str) -> bool:
    """Whether a callable parameter's string is meant as ``module:function`` (it has a colon).

    An expression of ``t`` never contains a colon, so every such string is
    judged as a reference (and refused precisely when malformed).
    """
    return ":" in text


def parse_reference(text: str) -> CodeReference:
    """The reference written as ``text``; ReferenceProblem saying what is wrong with it."""
    module, _, name = text.strip().partition(":")
    module, name = module.strip(), name.strip()
    if not module:
        raise ReferenceProblem(f"{text.strip()!r}: give the module before ':' (module:function)")
    for part in module.split("."):
        if not _is_name(part):
            raise ReferenceProblem(
                f"{text.strip()!r}: {module!r} is not a module path (dotted Python names)"
            )
        if part.startswith("__"):
            raise ReferenceProblem(f"{text.strip()!r}: module {module!r} names a dunder, {part!r}")
    if "." in name:
        raise ReferenceProblem(
            f"{text.strip()!r}: after ':' give one module-level function, not a path "
            f"{name!r} (define the function at the top level of {module!r})"
        )
    if not _is_name(name):
        raise ReferenceProblem(
            f"{text.strip()!r}: {name!r} is not a function name (module:function)"
        )
    if name.startswith("_"):
        raise ReferenceProblem(
            f"{text.strip()!r}: {name!r} starts with '_'; a reference names a public "
            "module-level function"
        )
    return CodeReference(module, name)


def _is_name(text: str) -> bool:
    return text.isidentifier() and text.isascii() and not keyword.iskeyword(text)


@dataclass(frozen=True)
class CodeReference:
    """``module:name``, checked as text: a module path and one public module-level name."""

    module: str
    name: str

    def __str__(self) -> str:
        return f"{self.module}:{self.name}"

    def locate(self, folder: Path | None) -> ModuleSpec:
        """Where the module is, found without importing anything; ReferenceProblem if nowhere.

        A package's ``__init__`` is not run either: submodules are looked up in
        the package's folders by the path finder.
        """
        parts = self.module.split(".")
        with _searching(folder):
            try:
                spec = importlib.util.find_spec(parts[0])
            except (ImportError, ValueError) as exc:
                raise ReferenceProblem(f"cannot find module {parts[0]!r}: {exc}") from exc
            for i in range(1, len(parts)):
                if spec is None:
                    break
                name = ".".join(parts[: i + 1])
                if name in sys.modules:  # imported already (os.path): nothing runs
                    spec = getattr(sys.modules[name], "__spec__", None) or spec
                    continue
                locations = spec.submodule_search_locations
                if locations is None:
                    raise ReferenceProblem(f"{'.'.join(parts[:i])!r} is a module, not a package")
                spec = importlib.machinery.PathFinder.find_spec(name, list(locations))
        if spec is None:
            where = f" (searched {folder} and sys.path)" if folder is not None else ""
            raise ReferenceProblem(
                f"cannot import module {self.module!r}: no module named {self.module!r}{where}"
            )
        return spec

    def missing_name(self, spec: ModuleSpec) -> str | None:
        """Why the module's source shows no such function (None: it does, or cannot tell)."""
        names = module_names(spec)
        if names is None or self.name in names:
            return None
        public = sorted(n for n in names if not n.startswith("_"))
        close = difflib.get_close_matches(self.name, public, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        return (
            f"module {self.module!r} defines no {self.name!r} at its top level "
            f"(its source was read, not run){hint}"
        )

    def resolve(self, folder: Path | None) -> Any:
        """The function itself: imports the module (its top level runs: user code runs here)."""
        with _searching(folder):
            try:
                module = importlib.import_module(self.module)
            except ImportError as exc:
                raise ReferenceProblem(f"cannot import module {self.module!r}: {exc}") from exc
            except BlocksError:
                raise
            except Exception as exc:  # the user's module raised while it was imported
                raise ReferenceProblem(
                    f"importing module {self.module!r} failed: {type(exc).__name__}: {exc}"
                ) from exc
        try:
            obj = module.__dict__[self.name]
        except (KeyError, AttributeError) as exc:
            raise ReferenceProblem(f"module {self.module!r} has no {self.name!r}") from exc
        if not callable(obj):
            raise ReferenceProblem(f"{self} is a {type(obj).__name__}, not a function")
        return obj


@contextmanager
def _searching(folder: Path | None) -> Iterator[None]:
    """``folder`` (the diagram file's) first on ``sys.path`` for the duration."""
    added = folder is not None and str(folder) not in sys.path
    if added:
        sys.path.insert(0, str(folder))
    try:
        yield
    finally:
        if added:
            sys.path.remove(str(folder))


class UnresolvedCode:
    """Stands for a referenced function that was not imported (``blocks check``, ``show``).

    It is callable, so a block taking the function is built with the ports the
    file declares and every other check runs; calling it raises
    :class:`CodeNotImported`.
    """

    def __init__(self, reference: CodeReference) -> None:
        self.reference = reference
        self.__module__ = reference.module
        self.__qualname__ = reference.name

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        raise CodeNotImported(
            f"{self.reference} was not imported: the diagram was loaded without running "
            "code (load it with resolve_code=True to run it)"
        )

    def __repr__(self) -> str:
        return f"UnresolvedCode({str(self.reference)!r})"
