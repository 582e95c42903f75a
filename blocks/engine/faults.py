"""The errors that stop a run, worded as a user reads them: the time, the block, the port.

Every engine ends in these: a block that raised (:class:`BlockFailure`, its
exception kept as the cause) and the first value that is not finite
(:class:`NonFiniteError`, found in execution order among the tick's outputs,
then among the new states).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine.backend import Backend
from blocks.engine.diagram import Diagram
from blocks.errors import BlockFailure, NonFiniteError


def block_failure(t: float, k: int, stage: str, name: str, exc: Exception) -> BlockFailure:
    """The error of block ``name`` failing in ``stage`` at tick ``k`` (time ``t``, s)."""
    detail = str(exc) or type(exc).__name__
    if name == "?":  # the generated tick failed, its interpreted replay did not
        return BlockFailure(
            f"t = {t:.6g} s (tick {k}): the generated loop failed with "
            f"{type(exc).__name__}: {detail}, where the interpreted loop did not; a block "
            "probably returns outputs that do not match its declared ports "
            "(Simulator(..., engine='interpreted') runs without generated code)",
            time=t,
        )
    return BlockFailure(
        f"t = {t:.6g} s (tick {k}): block {name!r} failed in {stage}(): "
        f"{type(exc).__name__}: {detail}",
        time=t,
        block=name,
    )


def raise_non_finite(
    diagram: Diagram, backend: Backend, k: int, t: float, tick: Any, values: list, states: list
) -> None:
    """Raise NonFiniteError at the first output port, else state, of ``tick`` that is not finite.

    ``values`` are the tick's outputs per slot, ``states`` the new states per block.
    Returns when every value is finite (the finite check's sum overflowed: no fault).
    """
    names = list(diagram.blocks)
    for index, _output, _get, lo, hi in tick.outputs:
        block = diagram.blocks[names[index]]
        for port, slot in zip(block.output_ports, range(lo, hi), strict=True):
            where = _first_non_finite(backend, values[slot])
            if where is not None:
                raise NonFiniteError(
                    f"t = {t:.6g} s (tick {k}): block {names[index]!r} output "
                    f"{port.name}{where} is not finite; the run stopped there",
                    time=t,
                    block=names[index],
                    port=port.name,
                )
    for index, _update, _get in tick.updates:
        where = _first_non_finite(backend, states[index])
        if where is not None:
            raise NonFiniteError(
                f"t = {t:.6g} s (tick {k}): block {names[index]!r} state{where} is not "
                "finite after its update; the run stopped there",
                time=t,
                block=names[index],
                port="state",
            )


def _first_non_finite(backend: Backend, components: tuple) -> str | None:
    for i, comp in enumerate(components):
        if not backend.all_finite(comp):
            if backend.members is None:
                return f"[{i}] = {comp!r}"
            bad = int(np.flatnonzero(~np.isfinite(comp))[0])
            return f"[{i}] of member {bad} = {comp[bad]!r}"
    return None
