"""The errors of a solver that could not reach the next tick, named by time and block."""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.errors import NonFiniteError, SimulationError

#: What each failing status of the stepper means to a user, and what to do about it.
_ADVICE = {
    -1: "the step size fell below what float64 resolves; a state may be running away, or "
    "the right-hand side may be discontinuous without a zero crossing to locate the switch",
    -2: "the continuous states are stiff (an explicit method would need tiny steps); use an "
    "implicit method: solver method radau or bdf",
    -4: "the solver needed more steps than max_steps between two ticks; raise solver "
    "max_steps, loosen rtol/atol, or the problem may be stiff (solver method radau or bdf)",
}


def solver_failure(
    solver: Any, status: int, t: float, y: np.ndarray, args: tuple
) -> SimulationError:
    """The error of an integration that stopped with ``status`` at time ``t`` (s)."""
    part = solver.part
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
