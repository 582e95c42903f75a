"""A diagram file with new values written in: the text changed where each value stands, and
nowhere else, so that its comments, order and layout stay as the author wrote them.

A value is found by its path in the file (``("parameters", "Kp")``,
``("blocks", "arm", "ke")``, ``("blocks", "controller", "theta0", 1)``): the YAML
text is composed (PyYAML's safe composer: nodes with their start and end in the
text, no Python objects) and walked along the path to a scalar, whose text is
replaced by the number. A block parameter the file leaves at its default is
added as a line of the block's mapping. ``blocks tune`` and ``blocks fit`` load
the result again before they write it, so that a file that would not load is never
written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import yaml

from blocks.design.errors import DesignError
from blocks.design.parameters import Parameter

Path = tuple[Any, ...]


def number_text(value: float) -> str:
    """``value`` as a YAML number, to 10 significant digits (what a re-run reproduces)."""
    text = repr(float(f"{float(value):.10g}"))
    return text if "inf" not in text and "nan" not in text else f'"{text}"'


def value_paths(parameter: Parameter, file_parameters: Mapping[str, Any]) -> list[Path]:
    """Where ``parameter``'s value is written: the file parameter's entry, else the entry
    of each block parameter it names (top-level blocks only)."""
    if parameter.name in file_parameters:
        return [("parameters", parameter.name)]
    paths = []
    for target in parameter.targets:
        if "." in target.block:
            raise DesignError(
                f"parameter {parameter.name!r} is inside subsystem "
                f"{target.block.rpartition('.')[0]!r}: its new value is in the report, but "
                "writing it into the subsystem's file is not done; set it there by hand"
            )
        path: Path = ("blocks", target.block, target.key)
        paths.append(path if target.component is None else (*path, target.component))
    return paths


def with_values(text: str, filename: str, values: Sequence[tuple[Path, float]]) -> str:
    """``text`` with each path's value replaced by its number (see the module doc)."""
    root = _compose(text, filename)
    edits: list[tuple[int, int, str]] = []
    for path, value in values:
        edits.append(_edit(root, text, path, number_text(value), filename))
    out = text
    for start, end, new in sorted(edits, reverse=True):
        out = out[:start] + new + out[end:]
    return out


def _compose(text: str, filename: str) -> yaml.Node:
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        raise DesignError(f"{filename} cannot be read back as YAML: {exc}") from None
    if not isinstance(root, yaml.MappingNode):
        raise DesignError(f"{filename} is not a mapping")
    return root


def _edit(root: yaml.Node, text: str, path: Path, new: str, filename: str) -> tuple[int, int, str]:
    """(start, end, replacement) of the value at ``path``: its scalar, or a new line."""
    node = root
    for depth, key in enumerate(path):
        child = _child(node, key)
        if child is None:
            last = depth == len(path) - 1 and isinstance(key, str)
            if last and isinstance(node, yaml.MappingNode):
                return _new_entry(node, text, key, new, filename)
            where = ".".join(str(k) for k in path)
            raise DesignError(f"{filename}: no value at {where} to write the new one into")
        node = child
    if not isinstance(node, yaml.ScalarNode):
        where = ".".join(str(k) for k in path)
        raise DesignError(f"{filename}: {where} is not one value that can take a number")
    return _aligned(text, node.start_mark.index, node.end_mark.index, new)


def _aligned(text: str, start: int, end: int, new: str) -> tuple[int, int, str]:
    """The edit, with the spaces before a comment on the same line widened or narrowed so that
    the comment stays in its column (at least one space stays)."""
    rest = text[end:]
    spaces = len(rest) - len(rest.lstrip(" "))
    if end + spaces < len(text) and text[end + spaces] == "#":
        wanted = spaces - (len(new) - (end - start))
        return start, end + spaces, new + " " * max(1, wanted)
    return start, end, new


def _child(node: yaml.Node, key: Any) -> yaml.Node | None:
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                return v
        return None
    if isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
        return node.value[key]
    return None


def _new_entry(
    node: yaml.MappingNode, text: str, key: str, new: str, filename: str
) -> tuple[int, int, str]:
    """A line ``key: new`` after the last entry of a block-style mapping."""
    if node.flow_style or not node.value:
        raise DesignError(f"{filename}: cannot add {key} to a mapping written on one line")
    first_key, _ = node.value[0]
    indent = first_key.start_mark.column
    _, last_value = node.value[-1]
    mark = last_value.end_mark
    if mark.column == 0 and mark.index > 0:  # a nested block ends at the next line's start
        end = mark.index - 1
    else:
        end = text.find("\n", mark.index)
        end = len(text) if end < 0 else end
    return end, end, "\n" + " " * indent + f"{key}: {new}"
