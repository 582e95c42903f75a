"""The design loop: sensitivities of a run to its parameters, tuning, and fitting to data.

* :func:`sensitivities` / :class:`Sensitivities`: every recorded signal and its exact
  derivatives with respect to chosen parameters, from the traced tick programs in
  forward mode (:mod:`blocks.design.sensitivity`); a metric's gradient from them
  (:mod:`blocks.design.metrics`);
* :func:`~blocks.design.tune.tune`: a metric minimized subject to others and to
  parameter bounds, with those gradients (``blocks tune``);
* :func:`~blocks.design.fit.fit`: parameters estimated from measured signals by least
  squares, with confidence intervals (``blocks fit``).

The names below are imported when first used, so that a diagram file's loader can read
the ``tune:`` and ``fit:`` sections (:mod:`blocks.design.spec`) without the rest.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "DesignError": "blocks.design.errors",
    "SensitivityError": "blocks.design.errors",
    "Parameter": "blocks.design.parameters",
    "Target": "blocks.design.parameters",
    "block_parameter": "blocks.design.parameters",
    "Sensitivities": "blocks.design.sensitivity",
    "SensitivityResults": "blocks.design.sensitivity",
    "sensitivities": "blocks.design.sensitivity",
    "metric_gradient": "blocks.design.metrics",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'blocks.design' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


def __dir__() -> list[str]:
    return __all__
