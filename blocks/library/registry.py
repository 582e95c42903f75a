"""The block library's registry: block types by name, with their documented parameters.

A block class's constructor signature is the one source of its parameter names
and defaults; its numpy-style docstring ("Parameters" section) gives each one's
meaning and unit. Front ends (YAML, ``blocks list``, the docs) read them here.
"""

from __future__ import annotations

import difflib
import inspect
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, TypeVar

from blocks.engine.block import Block
from blocks.errors import DiagramError

B = TypeVar("B", bound=type[Block])

_TYPES: dict[str, type[Block]] = {}


def register(type_name: str) -> Callable[[B], B]:
    """Class decorator: make a Block subclass available under ``type_name``."""

    def decorate(cls: B) -> B:
        if type_name in _TYPES and _TYPES[type_name] is not cls:
            raise ValueError(f"block type {type_name!r} is registered twice")
        cls.type_name = type_name
        _TYPES[type_name] = cls
        return cls

    return decorate


def block_types() -> dict[str, type[Block]]:
    """Every registered block type, by name, sorted."""
    _load_library()
    return dict(sorted(_TYPES.items()))


def block_class(type_name: str) -> type[Block]:
    """The class registered as ``type_name``; DiagramError with the closest names otherwise."""
    _load_library()
    if type_name not in _TYPES:
        close = difflib.get_close_matches(type_name, list(_TYPES), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise DiagramError(f"unknown block type {type_name!r}{hint}")
    return _TYPES[type_name]


@dataclass(frozen=True)
class ParameterInfo:
    """One constructor parameter of a block type."""

    name: str
    required: bool
    default: Any
    annotation: str
    doc: str


@dataclass(frozen=True)
class BlockTypeInfo:
    """A block type as documentation sees it."""

    name: str
    cls: type[Block]
    summary: str
    doc: str
    parameters: tuple[ParameterInfo, ...]


def describe(type_name: str) -> BlockTypeInfo:
    """The documented parameters and summary of block type ``type_name``."""
    cls = block_class(type_name)
    doc = inspect.getdoc(cls) or ""
    param_docs = _parameter_docs(doc)
    params = []
    for name, p in inspect.signature(cls.__init__).parameters.items():
        if name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        required = p.default is inspect.Parameter.empty
        annotation = (
            p.annotation if isinstance(p.annotation, str) else getattr(p.annotation, "__name__", "")
        )
        params.append(
            ParameterInfo(
                name=name,
                required=required,
                default=None if required else p.default,
                annotation=str(annotation),
                doc=param_docs.get(name, ""),
            )
        )
    summary = doc.split("\n\n", 1)[0].replace("\n", " ") if doc else ""
    return BlockTypeInfo(type_name, cls, summary, doc, tuple(params))


def _parameter_docs(doc: str) -> dict[str, str]:
    """``name -> text`` from the "Parameters" section of a numpy-style docstring."""
    match = re.search(r"^Parameters\n-+\n(.*?)(?:\n\S[^\n]*\n-+\n|\Z)", doc, re.S | re.M)
    if not match:
        return {}
    docs: dict[str, str] = {}
    current: list[str] = []
    for line in match.group(1).splitlines():
        if line and not line.startswith(" "):
            current = []
            for name in line.split(":")[0].split(","):
                docs[name.strip()] = ""
            names = [n.strip() for n in line.split(":")[0].split(",")]
            current = names
        elif current:
            for name in current:
                docs[name] = (docs[name] + " " + line.strip()).strip()
    return docs


#: Entry-point group through which other packages (``fmu``) add block types.
ENTRY_POINT_GROUP = "blocks.block_types"

_plugins_loaded = False


def _load_library() -> None:
    """Register the built-in block types and those of installed plugins (once)."""
    global _plugins_loaded
    import blocks.library  # noqa: F401 - importing registers the block types

    if _plugins_loaded:
        return
    _plugins_loaded = True
    for entry in entry_points(group=ENTRY_POINT_GROUP):
        try:
            entry.load()
        except ImportError as exc:
            warnings.warn(
                f"block types of plugin {entry.name!r} ({entry.value}) could not be loaded: {exc}",
                stacklevel=2,
            )
