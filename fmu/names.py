"""FMI's names: structured variable names (one regular expression per name, linear time),
the text XML can hold, and model identifiers.

The grammar (FMI 2.0 section 2.2.9, FMI 3.0 section 2.4.7.5)::

    name        = identifier | "der(" identifier ["," unsignedInteger] ")"
    identifier  = B-name [arrayIndices] {"." B-name [arrayIndices]}
    B-name      = nondigit {digit | nondigit} | Q-name
    Q-name      = "'" (Q-char | escape) {Q-char | escape} "'"
    arrayIndices = "[" unsignedInteger {"," unsignedInteger} "]"

A flat name may be any text without carriage return, line feed or tab.

Any text in a model description is XML 1.0 character data: no control character
but tab, line feed and carriage return, no surrogate, not U+FFFE or U+FFFF
(XML 1.0 section 2.2). A model identifier is a C identifier of ASCII letters,
digits and underscores (FMI 2.0 section 2.2.1, FMI 3.0 section 2.4.1: it names
the binary and prefixes its functions), here at most :data:`MAX_IDENTIFIER`
characters, so that its file name ``<identifier>.so`` fits every file system.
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
#: Longest model identifier written (file systems take 255 bytes for ``<identifier>.so``).
MAX_IDENTIFIER = 128
_C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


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


def xml_text_problem(text: str) -> str | None:
    """None if XML 1.0 can hold ``text``, else what it cannot hold and where (1-based)."""
    found = _NOT_XML.search(text)
    if found is None:
        return None
    return (
        f"has the character U+{ord(found.group()):04X} at position {found.start() + 1}, "
        "which XML cannot hold"
    )


def identifier_problem(name: str) -> str | None:
    """None if ``name`` is a model identifier as written here, else why it is not."""
    if len(name) > MAX_IDENTIFIER:
        return f"has {len(name)} characters, more than the {MAX_IDENTIFIER} of a model identifier"
    if _C_IDENTIFIER.fullmatch(name) is None:
        return (
            "is not a model identifier (a C identifier: ASCII letters, digits and _, not "
            "starting with a digit)"
        )
    return None


def model_identifier(model_name: str) -> str:
    """The model identifier made from ``model_name``: every other character becomes ``_``."""
    name = "".join(c if c.isascii() and (c.isalnum() or c == "_") else "_" for c in model_name)
    return name if name and not name[0].isdigit() else "m_" + name
