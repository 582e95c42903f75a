"""python-control, imported when a block first needs it rather than when the library loads.

Importing python-control takes about a second (it imports scipy.signal,
scipy.stats and matplotlib.pyplot); ``blocks list``, ``blocks --help`` and every
diagram without an LTI block need none of it. ``control`` here stands for the
module and imports it at the first attribute looked up on it.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any


class LazyModule:
    """A module imported at the first attribute asked of it."""

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attribute: str) -> Any:
        if attribute.startswith("__"):
            raise AttributeError(attribute)
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attribute)


control: Any = LazyModule("control")
