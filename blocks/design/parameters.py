"""The parameters a design study varies, and the diagram with other values of them.

A parameter is a number that the constructor of one or more blocks takes: ``arm.ke``
(parameter ``ke`` of block ``arm``), ``controller.theta0[1]`` (a component of a vector
parameter), or one name that several blocks receive as they are (a diagram file's
``Kp``, which both the lambda filter and the controller take: see
:mod:`blocks.design.file_parameters`). Each place that receives it is a :class:`Target`.

Other values are given to a diagram by building the blocks that receive them again,
with the block's own constructor (``type(block)(**block.parameters())``, the others
as they were), so that whatever a block derives from its parameters (a filter's
discretized matrices) is derived again.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.design.errors import DesignError
from blocks.engine.diagram import Diagram
from blocks.engine.members import Members
from blocks.engine.scoped_names import split_last
from blocks.errors import BlocksError
from blocks.suggestions import similar


@dataclass(frozen=True)
class Target:
    """One constructor parameter of one block, or one component of it (``component``)."""

    block: str
    key: str
    component: int | None = None

    def __str__(self) -> str:
        index = "" if self.component is None else f"[{self.component}]"
        return f"{self.block}.{self.key}{index}"


@dataclass(frozen=True)
class Parameter:
    """A number of a diagram that a study varies: its name and where it goes."""

    name: str
    targets: tuple[Target, ...]

    def __str__(self) -> str:
        return self.name


_ITEM = re.compile(r"^(?P<path>[A-Za-z_][\w.]*)(\[(?P<index>\d+)\])?$")


def block_parameter(diagram: Diagram, text: str) -> Parameter:
    """The parameter ``block.key`` or ``block.key[i]`` of ``diagram``; DesignError naming the
    block or the key (with the close names) when there is none, or when it is not a number."""
    match = _ITEM.match(text.strip())
    if match is None or "." not in match["path"]:
        raise DesignError(
            f"a parameter is written block.parameter or block.parameter[i], got {text!r}"
        )
    try:
        block, key = split_last(match["path"])
    except BlocksError:
        raise DesignError(
            f"a parameter is written block.parameter or block.parameter[i], got {text!r}"
        ) from None
    component = None if match["index"] is None else int(match["index"])
    if block not in diagram.blocks:
        close = similar(block, diagram.blocks)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise DesignError(f"parameter {text!r}: there is no block {block!r}{hint}", block=block)
    target = Target(block, key, component)
    current_value(diagram, target, text)  # checks the key and that it is a number
    return Parameter(text.strip(), (target,))


def current_value(diagram: Diagram, target: Target, name: str = "") -> float:
    """The value ``target`` has in ``diagram``; DesignError when it is not one number."""
    label = name or str(target)
    params = diagram.blocks[target.block].parameters()
    if target.key not in params:
        close = similar(target.key, params)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        known = ", ".join(params) or "none"
        raise DesignError(
            f"parameter {label!r}: block {target.block!r} has no parameter {target.key!r}{hint} "
            f"(its parameters: {known})",
            block=target.block,
        )
    value = params[target.key]
    if target.component is not None:
        try:
            value = np.asarray(value, dtype=float).reshape(-1)[target.component]
        except (TypeError, ValueError, IndexError):
            raise DesignError(
                f"parameter {label!r}: {target.block}.{target.key} has no component "
                f"[{target.component}] (it is {value!r})",
                block=target.block,
            ) from None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise DesignError(
            f"parameter {label!r}: {target.block}.{target.key} is {value!r}, not a number"
            + ("; name one component, [i]" if isinstance(value, (list, tuple)) else ""),
            block=target.block,
        )
    if isinstance(value, (int, np.integer)) and target.component is None:
        raise DesignError(
            f"parameter {label!r}: {target.block}.{target.key} is a whole number ({value}), "
            "a count or a size, not a value to vary",
            block=target.block,
        )
    if not math.isfinite(float(value)):
        raise DesignError(f"parameter {label!r} is {value!r}, not a finite number")
    return float(value)


def values_of(diagram: Diagram, parameters: Sequence[Parameter]) -> np.ndarray:
    """The values the parameters have in ``diagram`` (each its first target's)."""
    return np.array([current_value(diagram, p.targets[0], p.name) for p in parameters])


def with_values(
    diagram: Diagram, parameters: Sequence[Parameter], values: Sequence[Any]
) -> Diagram:
    """A copy of ``diagram`` whose blocks take ``values`` for ``parameters`` (rebuilt; the
    blocks that take none are shared). A value is a number, or ``Members`` of numbers for a
    whole parameter (not a component). DesignError when a block refuses a value."""
    changes: dict[str, dict[str, Any]] = {}
    for parameter, value in zip(parameters, values, strict=True):
        for target in parameter.targets:
            params = changes.setdefault(target.block, {})
            if target.component is None:
                params[target.key] = value if isinstance(value, Members) else float(value)
                continue
            old = params.get(target.key, diagram.blocks[target.block].parameters()[target.key])
            params[target.key] = _with_component(old, target.component, float(value))
    out = copy.copy(diagram)
    out.blocks = dict(diagram.blocks)
    for name, params in changes.items():
        block = diagram.blocks[name]
        try:
            out.blocks[name] = type(block)(**{**block.parameters(), **params})
        except (BlocksError, ValueError, TypeError, ArithmeticError) as exc:
            given = ", ".join(f"{k} = {_short(v)}" for k, v in params.items())
            raise DesignError(
                f"block {name!r} cannot be built with {given}: {exc}", block=name
            ) from exc
    return out


def _with_component(value: Any, index: int, new: float) -> Any:
    """``value`` (a list, tuple or array of numbers, nested for a matrix) with flat entry
    ``index`` replaced, of the same kind."""
    array = np.array(value, dtype=float)
    array.reshape(-1)[index] = new
    if isinstance(value, np.ndarray):
        return array
    nested = array.tolist()
    if isinstance(value, tuple):
        return tuple(tuple(r) if isinstance(r, list) else r for r in nested)
    return nested


def _short(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else repr(value)
