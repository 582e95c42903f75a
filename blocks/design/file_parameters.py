"""A diagram file's parameters as what a study varies: the blocks that take each one.

A file's parameter (``Kp`` in ``parameters:``) reaches blocks through their
parameter values (``Kp: Kp`` in two blocks). Which ones is found by loading the
file once more with the parameter at another value (a ``--set``) and comparing
the blocks' constructor parameters: each that took the new value, or a
component that did, is a :class:`~blocks.design.parameters.Target`. A block
parameter computed from it (``K: 2*Kp``) or a base step or duration that uses it
is not followed: the study names the block parameter instead, or leaves it.
``block.param`` names a block's parameter directly (as ``--set`` does).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from blocks.design.errors import DesignError
from blocks.design.parameters import Parameter, Target, block_parameter
from blocks.diagram_file import DiagramFile, load_diagram


def file_parameters(
    file: DiagramFile, names: Sequence[str], overrides: Mapping[str, Any] | None = None
) -> list[Parameter]:
    """The parameters ``names`` of the loaded ``file`` (loaded with ``overrides``)."""
    return [file_parameter(file, name, overrides) for name in names]


def file_parameter(
    file: DiagramFile, name: str, overrides: Mapping[str, Any] | None = None
) -> Parameter:
    """One parameter of ``file``: a file parameter's targets found by a probe load, or a
    ``block.param`` of its (flattened) diagram. DesignError says why it cannot be varied."""
    if "." in name:
        return block_parameter(file.diagram, name)
    if name not in file.parameters:
        known = ", ".join(file.parameters) or "none"
        raise DesignError(f"no parameter {name!r} in {file.path} (its parameters: {known})")
    value = file.parameters[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DesignError(f"parameter {name!r} is {value!r}, not a finite number to vary")
    probe = float(value) + (1.0 + abs(float(value))) * 0.0123
    moved = load_diagram(file.path, overrides={**(overrides or {}), name: probe})
    if moved.base_step != file.base_step or moved.duration != file.duration:
        raise DesignError(
            f"parameter {name!r} sets the base step or the duration: it shapes the run, it is "
            "not a value to vary"
        )
    targets: list[Target] = []
    for block_name, block in file.diagram.blocks.items():
        other = moved.diagram.blocks.get(block_name)
        if other is None:
            raise DesignError(f"parameter {name!r} changes which blocks the diagram has")
        before, after = block.parameters(), other.parameters()
        for key, old in before.items():
            targets += _targets(name, block_name, key, old, after.get(key), float(value), probe)
    if not targets:
        raise DesignError(f"parameter {name!r} is used by no block: varying it changes nothing")
    return Parameter(name, tuple(targets))


def _targets(
    name: str, block: str, key: str, old: Any, new: Any, value: float, probe: float
) -> list[Target]:
    """Where ``key`` of ``block`` takes the parameter: itself, some of its components, or none.
    DesignError when it changed otherwise (computed from the parameter)."""
    if _same(old, new):
        return []
    try:
        a = np.asarray(old, dtype=float).reshape(-1)
        b = np.asarray(new, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        a = b = None
    if a is None or a.shape != b.shape:
        raise DesignError(
            f"parameter {name!r} reaches {block}.{key}, which is not numbers: vary "
            f"{block}.{key}'s own values instead"
        )
    changed = np.flatnonzero(a != b)
    if not np.all((a[changed] == value) & (b[changed] == probe)):
        raise DesignError(
            f"parameter {name!r} reaches {block}.{key} through an expression (it is not the "
            f"parameter's value itself): vary {block}.{key} instead, or write it as {name}"
        )
    scalar = np.ndim(old) == 0
    return [Target(block, key, None if scalar else int(i)) for i in changed]


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True))
    except (TypeError, ValueError):
        return a is b or a == b
