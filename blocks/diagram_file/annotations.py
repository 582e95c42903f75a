"""Reading a constructor's type annotation (as text) to decide how to read a YAML value.

Only the shape matters here: is a string meant literally (``str``), as a
reference to Python code (``Callable``), or as an expression (anything else)?
Is a list a list of strings? Which annotation applies to a mapping's values?
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any

_SEQUENCES = {"Sequence", "list", "tuple", "Iterable", "Collection", "List", "Tuple"}
_MAPPINGS = {"Mapping", "dict", "Dict", "MutableMapping"}


@dataclass(frozen=True)
class Annotation:
    """One alternative of a (possibly union) annotation: ``name[args]``."""

    name: str
    args: tuple[Annotations, ...] = ()


Annotations = tuple[Annotation, ...]  # the alternatives of a union

ANY: Annotations = (Annotation("Any"),)


def annotation_text(annotation: Any) -> str:
    """An annotation object or string as text: ``float``, ``str | None``, ``Sequence[int]``."""
    if isinstance(annotation, str):
        return annotation
    if annotation is inspect.Parameter.empty:
        return ""
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "").replace("collections.abc.", "")


def constructor_annotations(cls: type) -> dict[str, Annotations]:
    """Each constructor parameter's annotation, parsed (from the signature itself, so that
    unions and generics keep their arguments whether or not the module defers annotations)."""
    result = {}
    for name, p in inspect.signature(cls.__init__).parameters.items():
        result[name] = parse_annotation(annotation_text(p.annotation))
    return result


def parse_annotation(text: str) -> Annotations:
    """The alternatives of an annotation text such as ``"Mapping[str, int] | None"``."""
    text = (text or "").strip()
    if not text or text in ("inspect._empty", "_empty"):
        return ANY
    if text.startswith("Optional[") and text.endswith("]"):
        return (*parse_annotation(text[9:-1]), Annotation("None"))
    if text.startswith("Union[") and text.endswith("]"):
        return tuple(a for part in _split(text[6:-1], ",") for a in parse_annotation(part))
    alternatives = []
    for part in _split(text, "|"):
        part = part.strip()
        if "[" in part and part.endswith("]"):
            head, inner = part.split("[", 1)
            args = tuple(parse_annotation(a) for a in _split(inner[:-1], ","))
            alternatives.append(Annotation(_base(head), args))
        else:
            alternatives.append(Annotation(_base(part)))
    return tuple(alternatives)


def _base(name: str) -> str:
    name = name.strip().strip("'\"")
    return name.rsplit(".", 1)[-1]


def _split(text: str, sep: str) -> list[str]:
    parts, depth, current = [], 0, []
    for ch in text:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        if ch == sep and depth == 0:
            parts.append("".join(current))
            current = []
        else:
            current.append(ch)
    parts.append("".join(current))
    return [p for p in parts if p.strip()]


def names(alternatives: Annotations) -> set[str]:
    return {a.name for a in alternatives}


def wants_literal_string(alternatives: Annotations) -> bool:
    """``str`` is one of the alternatives: a string value is meant as text."""
    return "str" in names(alternatives)


def wants_text_only(alternatives: Annotations) -> bool:
    """``str`` and nothing else (but None): a number given there is a mistake."""
    return names(alternatives) - {"None"} == {"str"}


def wants_file_path(alternatives: Annotations) -> bool:
    """A file path (``PathLike``/``Path``): a relative one is relative to the diagram file."""
    return bool({"PathLike", "Path", "os.PathLike"} & names(alternatives))


#: The alternative that :func:`in_folder` adds: a file path that must stay in the diagram's folder.
_IN_FOLDER = Annotation("InFolder")


def in_folder(alternatives: Annotations) -> Annotations:
    """The annotation of a file parameter that a diagram file may take only from its folder."""
    return (*alternatives, _IN_FOLDER)


def wants_file_in_folder(alternatives: Annotations) -> bool:
    """A path that must lead to a file inside the diagram file's folder (see :func:`in_folder`)."""
    return _IN_FOLDER in alternatives


def wants_callable(alternatives: Annotations) -> bool:
    return "Callable" in names(alternatives)


def wants_integer_only(alternatives: Annotations) -> bool:
    """An ``int`` and no other number: an expression's integral result becomes an int."""
    kinds = names(alternatives) - {"None"}
    return "int" in kinds and not kinds & {"float", "Any", "complex", "Real", "Number"}


def wants_one_number(alternatives: Annotations) -> bool:
    """``float`` or ``int`` (or None) and nothing else: a list, a mapping, a boolean is wrong."""
    kinds = names(alternatives) - {"None"}
    return bool(kinds) and kinds <= {"float", "int"}


def element_annotation(alternatives: Annotations) -> Annotations:
    """The annotation of a list's elements (Any when none is written)."""
    for a in alternatives:
        if a.name in _SEQUENCES and a.args:
            if a.name in ("tuple", "Tuple") and len(a.args) != 1:
                if len(a.args) == 2 and names(a.args[1]) == {"..."}:
                    return a.args[0]
                return ANY
            return a.args[0]
    return ANY


def value_annotation(alternatives: Annotations) -> Annotations:
    """The annotation of a mapping's values (Any when none is written)."""
    for a in alternatives:
        if a.name in _MAPPINGS and len(a.args) == 2:
            return a.args[1]
    return ANY
