"""Which closed-loop analysis a diagram gets: discrete, continuous or hybrid.

* **discrete**: no block has a continuous state; the loop is the sampled tick
  map, linearized by finite differences (:mod:`blocks.analysis.linearize`).
* **continuous**: every block whose value matters between ticks is evaluated
  at the solver's minor steps (continuous blocks, and stateless blocks without
  a sample time) and no block has a discrete state: the ticks only record, the
  loop is the ODE dy/dt = f(t, y), and A = ∂f/∂y
  (:mod:`blocks.analysis.continuous_linearization`).
* **hybrid**: continuous states and some discrete block (a state updated at
  ticks, a sample time, an output held between ticks): the loop is the map over
  one hyperperiod, the solver integrating between ticks, by finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass

from blocks.engine.recorder import Recorder
from blocks.engine.simulator import Simulator


@dataclass(frozen=True)
class LoopKind:
    """``kind`` is ``discrete``, ``continuous`` or ``hybrid``; ``why`` says what made it so."""

    kind: str
    why: str


def loop_kind(sim: Simulator) -> LoopKind:
    """The kind of closed loop ``sim``'s diagram is (see the module docstring)."""
    part = sim.continuous
    if part is None:
        return LoopKind("discrete", "no block has a continuous state")
    minor = {slot.name for slot in part.minor}
    for name, block in sim.diagram.blocks.items():
        if isinstance(block, Recorder) or name in minor:
            continue
        if block.has_state:
            every = (
                f"every {block.sample_time.period:g} s" if block.sample_time else "at every tick"
            )
            return LoopKind("hybrid", f"block {name!r} has a discrete state, updated {every}")
        if block.sample_time is not None:
            return LoopKind(
                "hybrid", f"block {name!r} is sampled every {block.sample_time.period:g} s"
            )
        if not block.rewindable:
            return LoopKind(
                "hybrid", f"block {name!r} is not evaluated between ticks (its outputs hold)"
            )
    return LoopKind("continuous", "every state is continuous and nothing is held between ticks")
