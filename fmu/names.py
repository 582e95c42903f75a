"""FMI's structured variable names, checked with one regular expression per name (linear time).

The grammar (FMI 2.0 section 2.2.9, FMI 3.0 section 2.4.7.5)::

    name        = identifier | "der(" identifier ["," unsignedInteger] ")"
    identifier  = B-name [arrayIndices] {"." B-name [arrayIndices]}
    B-name      = nondigit {digit | nondigit} | Q-name
    Q-name      = "'" (Q-char | escape) {Q-char | escape} "'"
    arrayIndices = "[" unsignedInteger {"," unsignedInteger} "]"

A flat name may be any text without carriage return, line feed or tab.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

_Q_CHAR = r"""[A-Za-z0-9_!#$%&()*+,\-./:;<>=?@\[\]^{}|~ ]"""
_ESCAPE = r"""\\['"?\\abfnrtv]"""
_B_NAME = rf"(?:[A-Za-z_][A-Za-z0-9_]*|'(?:{_Q_CHAR}|{_ESCAPE})+')"
_INDICES = r"(?:\[[0-9]+(?:,[0-9]+)*\])"
_IDENTIFIER = rf"{_B_NAME}{_INDICES}?(?:\.{_B_NAME}{_INDICES}?)*"
STRUCTURED = re.compile(rf"(?:{_IDENTIFIER}|der\({_IDENTIFIER}(?:,[0-9]+)?\))")
_FLAT_FORBIDDEN = ("\r", "\n", "\t")

#: Most problems listed in one message.
LISTED = 5


def name_problems(names: Iterable[str], convention: str | None) -> list[str]:
    """The names that break ``convention`` (``"structured"`` or ``"flat"``, the default)."""
    problems = []
    for name in names:
        if convention == "structured":
            bad = STRUCTURED.fullmatch(name) is None
        else:
            bad = any(c in name for c in _FLAT_FORBIDDEN)
        if bad:
            problems.append(
                f"variable name {name!r} is not legal under the {convention or 'flat'} "
                "naming convention"
            )
            if len(problems) > LISTED:
                break
    return problems
