"""The errors of a solver that could not reach the next tick, named by time and block."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine.continuous.interval import M_GAP, M_LAST, M_NEXT
from blocks.engine.solver.constants import ZENO, ZENO_EVENTS
from blocks.errors import NonFiniteError, SimulationError

#: What each failing status of the stepper means to a user, and what to do about it.
_ADVICE = {
    -1: "the step size fell below what float64 resolves; a state may be running away, or "
    "the right-hand side may be discontinuous without a zero crossing to locate the switch",
    -2: "the continuous states are stiff (an explicit method would need tiny steps); use an "
    "implicit method: solver method radau or bdf",
    -4: "the solver needed more steps than max_steps between two ticks; raise solver "
    "max_steps, loosen rtol/atol, or the problem may be stiff (solver method radau or bdf), "
    "or its events come too often (a switch chattering: give it hysteresis)",
}


def solver_failure(
    solver: Any, status: int, t: float, y: np.ndarray, args: tuple
) -> SimulationError:
    """The error of an integration that stopped with ``status`` at time ``t`` (s)."""
    part = solver.part
    if status == ZENO:
        return _zeno_failure(solver, t)
    if status == -3:
        out = np.zeros_like(y)
        with np.errstate(all="ignore"):
            try:
                solver.functions.rhs(t, y, args, out)
            except Exception:
                out[:] = np.nan
        bad = np.flatnonzero(~(np.isfinite(out) & np.isfinite(y)))
        m = solver.functions.members or 1
        i = int(bad[0]) // m if bad.size else 0
        block = part.block_of_y(i) if part.size else "?"
        which = i - next(b.y.start for b in part.blocks if b.name == block)
        return NonFiniteError(
            f"t = {t:.6g} s: the continuous state {which} of block {block!r} or its derivative "
            "is not finite; the run stopped there",
            time=t,
            block=block,
        )
    names = ", ".join(repr(b.name) for b in part.blocks if b.y)
    advice = _ADVICE.get(status, f"the solver stopped with status {status}")
    return SimulationError(
        f"t = {t:.6g} s: the solver could not integrate the continuous states of {names}: {advice}",
        time=t,
        block=part.blocks[0].name if len(part.blocks) == 1 else None,
    )


def _zeno_failure(solver: Any, t: float) -> SimulationError:
    """The error of a run whose events accumulate at ``t`` (s): which block's, and what to do."""
    part = solver.part
    memory = solver.event_memory
    m = solver.functions.members or 1
    at_t = np.flatnonzero(memory[M_LAST] == t)
    index = int(at_t[np.argmin(memory[M_GAP, at_t])]) if at_t.size else 0
    surface = index // m
    block = part.block_of_surface(surface)
    member = f" in member {index % m}" if solver.functions.members is not None else ""
    gap, after = memory[M_GAP, index], memory[M_NEXT, index]
    if after < gap:  # shrinking: the geometric series of the gaps sums to the limit
        limit = t + after / (1.0 - after / gap)
        how = (
            f"come ever closer together ({gap:.3g} s apart at the last) and converge to "
            f"t = {limit:.9g} s, a time no run can pass (Zeno behaviour)"
        )
    else:
        how = (
            f"chatter: {ZENO_EVENTS} short gaps between them in a row, {gap:.3g} s at the last "
            "(too short for the run to tell them apart)"
        )
    return SimulationError(
        f"t = {t:.9g} s: the events of block {block!r} (surface {part.surface_name(surface)})"
        f"{member} {how}; the run stopped there. Give the block the state its events lead to "
        "in the limit (a bouncing ball: a mode that holds it on the floor once its speed at "
        "a bounce is below a threshold), or a switch hysteresis",
        time=t,
        block=block,
    )
