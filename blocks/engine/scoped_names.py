"""Scoped names: blocks inside subsystems are named by their path, ``controller.impedance``.

A block of a subsystem instance ``controller`` called ``impedance`` inside it is the
block ``controller.impedance`` of the flat diagram; its output port ``xa`` is the signal
``controller.impedance.xa`` and its parameter ``M`` is set as ``controller.impedance.M``.
Port and parameter names are identifiers, never dotted, so the one rule is: **the last
dot separates the owner (a block, or a subsystem) from the port or parameter**. Every
place that reads ``block.port`` or ``block.param`` (records, plots, ``--set``, sweeps,
metrics, results, analysis points) splits with these functions and no other.
"""

from __future__ import annotations

import re

from blocks.errors import WiringError

#: One name of a path: an identifier of letters, digits and underscores.
NAME = r"[A-Za-z_][A-Za-z0-9_]*"
#: A block's scoped name: names joined by dots (``controller.impedance``).
SCOPED = rf"{NAME}(?:\.{NAME})*"
#: ``block.port`` or ``block.port[i]``, the block scoped: groups block, port, component.
SIGNAL = re.compile(rf"^\s*({SCOPED})\.({NAME})\s*(?:\[\s*(\d+)\s*\])?\s*$")


def is_scoped_name(name: object) -> bool:
    """Whether ``name`` is a block name: identifiers joined by dots (``a``, ``a.b.c``)."""
    return isinstance(name, str) and bool(name) and all(p.isidentifier() for p in name.split("."))


def split_last(text: str) -> tuple[str, str]:
    """``"controller.impedance.xa"`` as ``("controller.impedance", "xa")``: owner and member.

    WiringError when ``text`` has no dot or a part is no identifier.
    """
    owner, dot, member = text.strip().rpartition(".")
    if not dot or not is_scoped_name(owner) or not member.isidentifier():
        raise WiringError(f"{text.strip()!r} is not of the form block.port")
    return owner, member


def owner_and_member(text: str) -> tuple[str, str]:
    """Owner and member of ``block.port`` or ``block.param`` without checking the parts
    (``""`` as the owner when there is no dot): for messages about names already refused."""
    owner, _, member = text.strip().rpartition(".")
    return owner, member


def split_signal(text: str) -> tuple[str, str, int | None] | None:
    """``block.port[i]`` as (block, port, i), ``block.port`` as (block, port, None);
    None when ``text`` is neither."""
    match = SIGNAL.match(text)
    if match is None:
        return None
    block, port, index = match.groups()
    return block, port, int(index) if index is not None else None


def scope_path(name: str) -> list[str]:
    """The subsystem instances a block is in, outermost first, and the block's own name:
    ``"a.b.c"`` is ``["a", "b", "c"]``."""
    return name.split(".")


def join(scope: str, name: str) -> str:
    """``name`` inside the subsystem instance ``scope`` (``""``: the top level)."""
    return f"{scope}.{name}" if scope else name
