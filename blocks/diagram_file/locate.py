"""Reading YAML text into plain values that remember where each key and value was written.

The text is composed with PyYAML's safe loader (no Python tags, no code) and
walked node by node, so that every mapping key and every value has a
``FILE:LINE:COLUMN`` position for error messages. Duplicate keys, which the
plain safe loader silently resolves to the last one, are errors here.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from blocks.diagram_file.limits import MAX_DEPTH, MAX_NODES
from blocks.errors import DiagramError

Path = tuple[Any, ...]

#: The safe loader, in C when PyYAML was built with libyaml (same nodes and marks, 5x faster).
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

_MERGE = "tag:yaml.org,2002:merge"
_PLAIN_COLLECTIONS = {"tag:yaml.org,2002:map", "tag:yaml.org,2002:seq"}

__all__ = ["MAX_DEPTH", "MAX_NODES", "Mark", "Region", "Source", "TooLarge", "read_source"]


class TooLarge(DiagramError):
    """YAML text over a cap of :mod:`blocks.diagram_file.limits` (nodes, nesting)."""


@dataclass(frozen=True)
class Mark:
    """A position in a file: 1-based line and column."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        if self.line == 0:  # not in a file: a command-line option
            return self.file
        return f"{self.file}:{self.line}:{self.column}"


@dataclass
class Source:
    """A diagram file's values, with the position of every value and key by its path.

    A path is the tuple of keys and list indices from the top, e.g.
    ``("blocks", "arm", "ke")``.
    """

    file: str
    data: Any
    values: dict[Path, Mark] = field(default_factory=dict)
    keys: dict[Path, Mark] = field(default_factory=dict)
    #: Text positions inside single-line plain or quoted strings: path -> column of the
    #: first character of the string's text (after an opening quote).
    text_starts: dict[Path, Mark] = field(default_factory=dict)

    def at(self, path: Path) -> Mark:
        """The position of the value at ``path``, or of its closest written ancestor."""
        path = tuple(path)
        while path:
            if path in self.values:
                return self.values[path]
            path = path[:-1]
        return self.values.get((), Mark(self.file, 1, 1))

    def within(self, path: Path, offset: int) -> Mark:
        """The position ``offset`` characters into the string at ``path`` (else the value's)."""
        start = self.text_starts.get(tuple(path))
        if start is None:
            return self.at(path)
        return Mark(start.file, start.line, start.column + offset)

    def key_at(self, path: Path) -> Mark:
        """The position of the key that names ``path`` (its value's position if unknown)."""
        path = tuple(path)
        return self.keys.get(path) or self.at(path)

    def relocate(self, path: Path, value: Any, mark: Mark) -> None:
        """``value`` now stands at ``path`` and was written at ``mark`` (a ``--set``
        option): every position inside it is that mark."""
        path = tuple(path)
        for positions in (self.values, self.text_starts):
            for p in [p for p in positions if p[: len(path)] == path]:
                del positions[p]
        stack = [(path, value)]
        while stack:
            p, v = stack.pop()
            self.values[p] = mark
            if isinstance(v, list):
                stack.extend(((*p, i), x) for i, x in enumerate(v))
            elif isinstance(v, dict):
                stack.extend(((*p, k), x) for k, x in v.items())

    def inside(self, path: Path) -> Region:
        """The part of the file at ``path``, read as a file of its own."""
        return Region(self, tuple(path))

    def copy(self) -> Source:
        """A copy whose values and positions can change without changing this one's."""
        return Source(
            self.file,
            copy.deepcopy(self.data),
            dict(self.values),
            dict(self.keys),
            dict(self.text_starts),
        )


@dataclass
class Region:
    """A part of a file that reads as a file of its own (the body of an inline subsystem,
    at ``prefix``): paths are relative to it, positions are the file's."""

    source: Source
    prefix: Path = ()

    @property
    def file(self) -> str:
        return self.source.file

    @property
    def data(self) -> Any:
        data = self.source.data
        for key in self.prefix:
            data = data[key]
        return data

    def at(self, path: Path) -> Mark:
        return self.source.at((*self.prefix, *path))

    def within(self, path: Path, offset: int) -> Mark:
        return self.source.within((*self.prefix, *path), offset)

    def key_at(self, path: Path) -> Mark:
        return self.source.key_at((*self.prefix, *path))

    def relocate(self, path: Path, value: Any, mark: Mark) -> None:
        self.source.relocate((*self.prefix, *path), value, mark)

    def inside(self, path: Path) -> Region:
        """The region at ``path`` within this one."""
        return Region(self.source, (*self.prefix, *path))


def read_source(
    text: str, file: str, *, caps: dict[str, int] | None = None
) -> tuple[Source, list[DiagramError]]:
    """The located values of ``text``, and the errors found (duplicate keys).

    DiagramError for YAML syntax; :class:`TooLarge` past the node or nesting cap,
    or when a top-level mapping named in ``caps`` has more entries than its cap
    (checked before any value is built).
    """
    try:
        loader = _LOADER(text)
        try:
            root = loader.get_single_node()
        finally:
            loader.dispose()
    except RecursionError as exc:  # the pure-Python composer recurses along the nesting
        raise TooLarge(
            f"YAML nested too deeply (a diagram file nests at most {MAX_DEPTH} levels)",
            location=f"{file}:1:1",
        ) from exc
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = Mark(file, mark.line + 1, mark.column + 1) if mark else Mark(file, 1, 1)
        problem = exc.problem or exc.context or "invalid YAML"
        if exc.context and exc.problem and exc.context_mark is not None:
            problem += f" ({exc.context} that starts at line {exc.context_mark.line + 1})"
        problem += _component_hint(text, mark.line if mark else None)
        raise DiagramError(f"YAML syntax: {problem}", location=str(where)) from exc
    except yaml.YAMLError as exc:
        raise DiagramError(f"YAML: {exc}", location=f"{file}:1:1") from exc
    source = Source(file, None)
    errors: list[DiagramError] = []
    if root is None:
        return source, errors
    _check_caps(root, caps or {}, file)
    walker = _Walker(source, loader, errors, node_cap(text))
    source.data = walker.value(root, ())
    return source, errors


#: ``block.port[i]`` written bare in a line: inside ``[...]`` YAML reads ``[i]`` as a list.
_BARE_COMPONENT = re.compile(r"(?<![\"'\w.])(\w+(?:\.\w+)+\[\d+\])")


def _component_hint(text: str, line: int | None) -> str:
    """A hint when the failing line shows a usual cause: a tab, a bare ``block.port[i]``."""
    lines = text.splitlines()
    if line is None or not 0 <= line < len(lines):
        return ""
    if lines[line][: len(lines[line]) - len(lines[line].lstrip())].count("\t"):
        return "; the line is indented with a tab: YAML indents with spaces"
    found = _BARE_COMPONENT.search(lines[line])
    if not found:
        return ""
    return f'; write a component in quotes, "{found.group(1)}"'


def _check_caps(root: yaml.Node, caps: dict[str, int], file: str) -> None:
    """Refuse a top-level section with more entries than its cap, at its key."""
    if not isinstance(root, yaml.MappingNode):
        return
    for key_node, value_node in root.value:
        cap = caps.get(key_node.value) if isinstance(key_node, yaml.ScalarNode) else None
        entries = len(value_node.value) if isinstance(value_node, yaml.MappingNode) else 0
        if cap is not None and entries > cap:
            m = key_node.start_mark
            raise TooLarge(
                f"the file has {entries} {key_node.value}, more than the cap of {cap}",
                location=f"{file}:{m.line + 1}:{m.column + 1}",
            )


def node_cap(text: str) -> int:
    """Most nodes ``text`` may expand to: :data:`MAX_NODES` plus one per character.

    A written node takes at least a character or two, so an honest file stays
    under its cap whatever its size; only aliases expand a text past it, and
    then the work stays proportional to the text.
    """
    return MAX_NODES + len(text)


class _Walker:
    def __init__(self, source: Source, loader: Any, errors: list[DiagramError], cap: int):
        self.source = source
        self.loader = loader
        self.errors = errors
        self.count = 0
        self.cap = cap

    def mark(self, node: yaml.Node) -> Mark:
        m = node.start_mark
        return Mark(self.source.file, m.line + 1, m.column + 1)

    def visit(self, node: yaml.Node, depth: int) -> None:
        """Count one more node reached at ``depth``; TooLarge past the caps."""
        self.count += 1
        if self.count > self.cap:
            raise TooLarge(
                f"the YAML expands to more than {self.cap} nodes (aliases?), the cap "
                f"({MAX_NODES} and one per character)",
                location=str(self.mark(node)),
            )
        if depth > MAX_DEPTH:
            raise TooLarge(
                f"the YAML nests lists and mappings more than {MAX_DEPTH} levels deep, the cap",
                location=str(self.mark(node)),
            )

    def value(self, node: yaml.Node, path: Path) -> Any:
        self.visit(node, len(path))
        self.source.values[path] = self.mark(node)
        if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
            self.plain_collection(node)
        if isinstance(node, yaml.MappingNode):
            return self.mapping(node, path)
        if isinstance(node, yaml.SequenceNode):
            return [self.value(item, (*path, i)) for i, item in enumerate(node.value)]
        quotes = 2 if node.style in ("'", '"') else 0
        span = node.end_mark.index - node.start_mark.index - quotes
        if node.start_mark.line == node.end_mark.line and span == len(node.value):
            mark = self.mark(node)  # the text maps one to one onto the line: columns inside it
            shift = quotes // 2
            self.source.text_starts[path] = Mark(mark.file, mark.line, mark.column + shift)
        try:
            return self.loader.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            raise DiagramError(
                f"YAML: {getattr(exc, 'problem', None) or exc}", location=str(self.mark(node))
            ) from exc
        except (ValueError, OverflowError) as exc:  # e.g. an impossible timestamp
            raise DiagramError(
                f"YAML: cannot read {node.value!r}: {exc}", location=str(self.mark(node))
            ) from exc

    def plain_collection(self, node: yaml.Node) -> None:
        """Refuse a tagged mapping or list (``!!python/object/apply:...``, ``!!set``, ``!x``).

        Scalars with such tags are refused by the safe loader's constructor; a
        collection is walked here, so its tag is checked here, not ignored.
        """
        if node.tag not in _PLAIN_COLLECTIONS:
            raise DiagramError(
                f"YAML tag {node.tag.replace('tag:yaml.org,2002:', '!!')!r} is not allowed "
                "(a diagram file takes plain mappings and lists)",
                location=str(self.mark(node)),
            )

    def mapping(self, node: yaml.MappingNode, path: Path) -> dict:
        result: dict = {}
        merged: list[tuple[yaml.Node, yaml.Node]] = []
        own: list[tuple[yaml.Node, yaml.Node]] = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE:
                merged.extend(self.merge_sources(value_node))
            else:
                own.append((key_node, value_node))
        own_keys = {k.value for k, _ in own if isinstance(k, yaml.ScalarNode)}
        # Keys written in the mapping win over merged ones; earlier merge sources over later.
        inherited, seen = [], set(own_keys)
        for key_node, value_node in merged:
            if isinstance(key_node, yaml.ScalarNode) and key_node.value not in seen:
                seen.add(key_node.value)
                inherited.append((key_node, value_node))
        for key_node, value_node in inherited:
            key = self.key(key_node)
            self.source.keys[(*path, key)] = self.mark(key_node)
            result[key] = self.value(value_node, (*path, key))
        for key_node, value_node in own:
            if not isinstance(key_node, yaml.ScalarNode):
                self.errors.append(
                    DiagramError("a key must be a plain name", location=str(self.mark(key_node)))
                )
                continue
            key = self.key(key_node)
            if key in result:
                first = self.source.keys[(*path, key)]
                self.errors.append(
                    DiagramError(
                        f"duplicate key {key!r} (first at line {first.line})",
                        location=str(self.mark(key_node)),
                    )
                )
                continue
            self.source.keys[(*path, key)] = self.mark(key_node)
            result[key] = self.value(value_node, (*path, key))
        return result

    def merge_sources(self, node: yaml.Node, depth: int = 1) -> list[tuple[yaml.Node, yaml.Node]]:
        """The key/value pairs a merge key (``<<: *defaults`` or a list of them) brings in.

        Merges of merges count as nesting, and every pair brought in as a node,
        so that chains of merges stay within the caps.
        """
        self.visit(node, depth)
        sources = node.value if isinstance(node, yaml.SequenceNode) else [node]
        pairs: list[tuple[yaml.Node, yaml.Node]] = []
        for source in sources:
            if not isinstance(source, yaml.MappingNode):
                raise DiagramError(
                    "a merge key (<<) takes a mapping or a list of mappings",
                    location=str(self.mark(source)),
                )
            for key_node, value_node in source.value:
                if key_node.tag == _MERGE:
                    pairs.extend(self.merge_sources(value_node, depth + 1))
                else:
                    self.visit(key_node, depth)
                    pairs.append((key_node, value_node))
        return pairs

    def key(self, node: yaml.ScalarNode) -> str:
        """A mapping key as text (``1:`` and ``yes:`` are keys "1" and "yes", not numbers)."""
        try:
            value = self.loader.construct_object(node, deep=True)
        except (yaml.YAMLError, ValueError, OverflowError):
            return str(node.value)
        return value if isinstance(value, str) else str(node.value)
