"""The "did you mean ...?" of error messages, within a budget of comparisons per file.

Finding the closest names compares the word with every candidate, so a file
with thousands of misspelt references to thousands of blocks would take
quadratic time to report. Each load shares one :class:`Hints`; once it has
spent :data:`~blocks.diagram_file.limits.HINT_BUDGET` comparisons, later
mistakes are reported without a suggestion.
"""

from __future__ import annotations

import difflib
from collections.abc import Collection

from blocks.diagram_file.limits import HINT_BUDGET


class Hints:
    """Close-name suggestions for one file's mistakes, with a shared comparison budget."""

    def __init__(self, budget: int = HINT_BUDGET) -> None:
        self.left = budget

    def close(self, word: str, candidates: Collection[str], n: int = 3) -> list[str]:
        """Up to ``n`` candidates close to ``word`` (none once the budget is spent)."""
        if len(candidates) > self.left:
            self.left = 0
            return []
        self.left -= len(candidates)
        return similar(word, candidates, n)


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
