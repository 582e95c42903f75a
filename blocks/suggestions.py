"""The "did you mean ...?" of error messages: the names closest to a misspelt one.

One function for every front end (a diagram file, the Python API, the command
line), so that a mistake is answered the same way wherever it is made.
"""

from __future__ import annotations

import difflib
from collections.abc import Collection


def similar(word: str, candidates: Collection[str], n: int = 3) -> list[str]:
    """Up to ``n`` candidates close to ``word``, ignoring case (``kp`` finds ``Kp``).

    A candidate equal to ``word`` but for case comes first.
    """
    by_folded: dict[str, str] = {}
    for c in candidates:
        by_folded.setdefault(str(c).casefold(), str(c))
    folded = word.casefold()
    found = difflib.get_close_matches(folded, list(by_folded), n=n)
    if folded in by_folded and folded not in found[:1]:
        found = [folded, *[f for f in found if f != folded]][:n]
    return [by_folded[f] for f in found]
