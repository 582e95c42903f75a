"""The "did you mean ...?" of error messages, within a budget of comparisons per file.

Finding the closest names compares the word with every candidate, so a file
with thousands of misspelt references to thousands of blocks would take
quadratic time to report. Each load shares one :class:`Hints`; once it has
spent :data:`~blocks.diagram_file.limits.HINT_BUDGET` comparisons, later
mistakes are reported without a suggestion.
"""

from __future__ import annotations

from collections.abc import Collection

from blocks.diagram_file.limits import HINT_BUDGET
from blocks.suggestions import similar

__all__ = ["Hints", "similar"]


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
