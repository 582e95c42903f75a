"""C identifiers and comments made from a diagram's names: nothing of a diagram reaches C raw.

A block, port or parameter name is an identifier in Python's sense, which may
hold letters that C does not take (``régulateur``); a model name is given by
the user. :func:`c_identifier` keeps ASCII letters, digits and ``_`` and writes
any other character as ``_`` (``_u00e9`` for a letter beyond ASCII, so that two
names stay apart), starts it with a letter, and keeps clear of C's keywords and
of the names a standard header reserves (a leading ``_``). :class:`Namer` makes
the names of one scope unique. :func:`comment_text` is any text made safe for a
``/* ... */`` comment.
"""

from __future__ import annotations

import re

#: C99's keywords (and the macros <math.h> and <stdint.h> define that a member could meet).
C_KEYWORDS = frozenset(
    [
        "auto",
        "break",
        "case",
        "char",
        "const",
        "continue",
        "default",
        "do",
        "double",
        "else",
        "enum",
        "extern",
        "float",
        "for",
        "goto",
        "if",
        "inline",
        "int",
        "long",
        "register",
        "restrict",
        "return",
        "short",
        "signed",
        "sizeof",
        "static",
        "struct",
        "switch",
        "typedef",
        "union",
        "unsigned",
        "void",
        "volatile",
        "while",
        "_Bool",
        "_Complex",
        "_Imaginary",
        "INFINITY",
        "NAN",
        "HUGE_VAL",
        "HUGE_VALF",
        "isfinite",
        "isnan",
        "isinf",
        "signbit",
        "fpclassify",
        "math_errhandling",
        "bool",
        "true",
        "false",
    ]
)
#: ``NAME_t`` types of C and POSIX headers that a model's ``NAME_t`` must not be (``pid_t``).
STANDARD_TYPES = frozenset(
    f"{stem}_t"
    for stem in [
        "blk",
        "blkcnt",
        "clock",
        "clockid",
        "dev",
        "div",
        "fd_mask",
        "fpos",
        "fsblkcnt",
        "fsfilcnt",
        "gid",
        "id",
        "idtype",
        "ino",
        "int8",
        "int16",
        "int32",
        "int64",
        "intmax",
        "intptr",
        "key",
        "ldiv",
        "lldiv",
        "mbstate",
        "mode",
        "nlink",
        "off",
        "pid",
        "ptrdiff",
        "pthread",
        "regoff",
        "rlim",
        "sig",
        "sigset",
        "size",
        "socklen",
        "ssize",
        "suseconds",
        "time",
        "timer",
        "uid",
        "uint8",
        "uint16",
        "uint32",
        "uint64",
        "uintmax",
        "uintptr",
        "useconds",
        "va_list",
        "wchar",
        "wctype",
        "wint",
    ]
)
_PLAIN = re.compile(r"[A-Za-z0-9_]")


def c_identifier(text: str, fallback: str = "x") -> str:
    """``text`` as a C identifier (see the module doc); ``fallback`` when nothing is left."""
    out = []
    for ch in str(text):
        if _PLAIN.fullmatch(ch):
            out.append(ch)
        elif ch.isalnum():
            out.append(f"_u{ord(ch):04x}")
        else:
            out.append("_")
    name = "".join(out).strip("_") or fallback
    if name[0].isdigit():
        name = f"{fallback}_{name}"
    if name in C_KEYWORDS:
        name = f"{name}_"
    return name


class Namer:
    """Unique C identifiers in one scope (the members of a struct, the names of a file)."""

    def __init__(self, taken: set[str] | None = None) -> None:
        self.taken: set[str] = set(taken or ())

    def name(self, text: str, fallback: str = "x") -> str:
        """``c_identifier(text)``, with ``_2``, ``_3``, ... added if that is taken already."""
        stem = c_identifier(text, fallback)
        name, n = stem, 2
        while name in self.taken:
            name, n = f"{stem}_{n}", n + 1
        self.taken.add(name)
        return name


#: Characters of units written in ASCII in a comment (``m/s²`` as ``m/s^2``).
_ASCII_UNITS = {"²": "^2", "³": "^3", "·": "."}


def comment_text(text: str, limit: int = 200) -> str:
    """``text`` for a C comment: printable ASCII (others as ``?``), no ``*/`` or ``/*``."""
    out = "".join(_ASCII_UNITS.get(c, c) for c in str(text)[:limit])
    out = "".join(c if 32 <= ord(c) < 127 else "?" for c in out)
    while "*/" in out or "/*" in out:
        out = out.replace("*/", "* /").replace("/*", "/ *")
    return out
