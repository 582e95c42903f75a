"""Mux and demux: join signals into one wider signal, and split one apart."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import chain, pairwise

from blocks.engine.block import Block
from blocks.errors import ParameterError
from blocks.library.registry import register


def _widths(widths: Sequence[int], kind: str) -> list[int]:
    result = [int(w) for w in widths]
    if not result or any(w < 1 for w in result):
        raise ParameterError(f"{kind}: widths must be a non-empty list of positive integers")
    return result


@register("mux")
class Mux(Block):
    """Concatenates its inputs u1, u2, ... into y = (u1, u2, ...).

    Parameters
    ----------
    widths
        Width of each input, in order; y has their sum.
    """

    def __init__(self, widths: Sequence[int] = (1, 1)) -> None:
        self.widths = _widths(widths, "mux")
        super().__init__(
            inputs={f"u{i + 1}": w for i, w in enumerate(self.widths)},
            outputs={"y": sum(self.widths)},
        )

    def output(self, t, state, inputs):
        return (tuple(chain.from_iterable(inputs)),)


@register("demux")
class Demux(Block):
    """Splits its input u into consecutive pieces y1, y2, ...

    Parameters
    ----------
    widths
        Width of each output, in order; u has their sum.
    """

    def __init__(self, widths: Sequence[int] = (1, 1)) -> None:
        self.widths = _widths(widths, "demux")
        bounds = [0]
        for w in self.widths:
            bounds.append(bounds[-1] + w)
        self._slices = [slice(a, b) for a, b in pairwise(bounds)]
        super().__init__(
            inputs={"u": bounds[-1]},
            outputs={f"y{i + 1}": w for i, w in enumerate(self.widths)},
        )

    def output(self, t, state, inputs):
        u = tuple(inputs[0])
        return tuple(u[s] for s in self._slices)
