"""The engines that run a plan's ticks: generated Python and numba-compiled code.

``interpreted``
    :meth:`Simulator._advance_interpreted`: every block called through the tick plans.
``python``
    the traced tick programs as one generated Python function (single runs; blocks
    that cannot be traced are called from it as they are).
``compiled``
    the traced tick programs compiled by numba, the whole tick loop in machine
    code, members in parallel; every block must trace.
``auto``
    ``compiled`` where the diagram allows it and compiling pays (the program is in
    the cache already, or the run is long enough that the compile time is won
    back), else ``python`` for a single run, else ``interpreted``.

All engines give the same results (the generated code performs the blocks' own
floating-point operations in their order). Faults keep the interpreted
semantics: the run stops at the first tick with a non-finite value or an
exception and names the block. The compiled engine stops at the faulty tick and
runs that one tick again interpreted, which names the fault exactly — its
blocks are all traced, so all can be rewound. The python engine does that too
when every block can be rewound; otherwise (an FMU in the diagram) it names
the fault from what the tick computed, and never calls a block twice.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from blocks.engine.trace.diagram_trace import DiagramTrace, trace_plan
from blocks.errors import DiagramError

if TYPE_CHECKING:
    from blocks.engine.simulator import Simulator

ENGINES = ("auto", "compiled", "python", "interpreted")

#: Estimated cost of one traced node per tick and member in generated Python (s).
PYTHON_NODE_COST = 3e-8
#: Estimated first compile of a traced program (s): a fixed part (the driver, numba's start
#: of a compile) and a part per line numba compiles (a traced node written out, or a read or
#: write of the frame; a block program compiled as a function of its own counts once, however
#: many blocks run it: :func:`~blocks.engine.trace.numba_source.compiled_size`). Measured
#: with time.process_time at a load average of about 5 on the 2-core machine
#: (benchmarks/bench_compile_cost.py): Figure 1 (about 1,100 lines) 2.4 s, a chain of 1,000
#: gains (about 10 lines) 1.1 s.
COMPILE_COST = (0.8, 1.5e-3)
#: The solver's part of a first compile of a diagram with continuous blocks (s).
CONTINUOUS_COMPILE_COST = 20.0
#: Estimated cost of one traced node of the continuous right-hand side per evaluation in
#: generated Python, the solver's own work included (s), and evaluations per tick (7 a step).
INTERPRETED_RHS_NODE_COST, RHS_EVALUATIONS_PER_TICK = 6e-7, 7
#: Below this estimated cost (s) a run is not worth loading numba for, even from the cache.
MIN_COMPILED_COST = 0.5


class EngineError(DiagramError):
    """The engine asked for cannot run this diagram (the message says which block and why)."""


@dataclass
class EngineChoice:
    """The engine a run uses, why, and what preparing it cost."""

    name: str
    note: str | None = None
    prepare_s: float = 0.0
    cache_hit: bool | None = None

    def metadata(self) -> dict[str, Any]:
        """What metadata.json records of the engine."""
        meta: dict[str, Any] = {"engine": self.name, "engine_prepare_s": self.prepare_s}
        if self.note:
            meta["engine_note"] = self.note
        if self.cache_hit is not None:
            meta["compile_cache_hit"] = self.cache_hit
        return meta


def choose_engine(sim: Simulator, requested: str, n_ticks: int | None) -> tuple[EngineChoice, Any]:
    """The engine for a run of ``n_ticks`` (None: unknown, e.g. single steps) and its runner."""
    if requested not in ENGINES:
        raise EngineError(f"engine must be one of {', '.join(ENGINES)}, got {requested!r}")
    if requested == "interpreted":
        return EngineChoice("interpreted"), None
    started = time.perf_counter()
    trace = trace_plan(sim.plan)
    members = sim.backend.members
    in_engine = sim.solver_options.in_engine
    why_not = _why_not_compiled(trace, in_engine) if requested != "python" else None
    if requested == "compiled":
        if why_not:
            raise EngineError(
                f"the compiled engine cannot run this diagram: {why_not}; the python engine runs it"
            )
        return _compiled(sim, trace, started)
    pays = requested == "auto" and _compiling_pays(sim, trace, n_ticks)
    if pays and not why_not:
        return _compiled(sim, trace, started)
    # Said only where compiling would have paid: a short run is not slowed by it.
    note = f"not compiled: {why_not}" if pays and why_not else None
    if members is not None:
        return EngineChoice("interpreted", note, time.perf_counter() - started), None
    from blocks.engine.python_runner import PythonRunner

    runner = PythonRunner(sim, trace)
    return EngineChoice("python", note, time.perf_counter() - started), runner


def _why_not_compiled(trace: DiagramTrace, solver_in_engine: bool = True) -> str | None:
    if trace.continuous_untraced:
        return f"the continuous part cannot be traced: {trace.continuous_untraced}"
    if trace.continuous is not None and not solver_in_engine:
        return "the solver method is scipy's (radau, bdf), which runs interpreted"
    if trace.opaque:
        name, reason = next(iter(trace.opaque.items()))
        more = len(trace.opaque) - 1
        also = f" (and {more} more block{'s' if more > 1 else ''})" if more else ""
        return f"block {name!r} cannot be traced: {reason}{also}"
    from blocks.engine.trace.numba_source import numba_available

    return numba_available()


def _compiling_pays(sim: Simulator, trace: DiagramTrace, n_ticks: int | None) -> bool:
    if n_ticks is None:
        return False
    from blocks.engine.trace.numba_source import compiled_size, is_cached

    nodes = sum(len(p.program.nodes) for p in trace.programs) / max(1, len(trace.programs))
    members = sim.backend.members or 1
    python_cost = PYTHON_NODE_COST * nodes * n_ticks * members * (20 if members > 1 else 1)
    compile_cost = COMPILE_COST[0] + COMPILE_COST[1] * compiled_size(trace)
    if trace.continuous is not None:
        rhs_nodes = len(trace.continuous.rhs.program.nodes)
        evaluations = RHS_EVALUATIONS_PER_TICK * n_ticks * members
        python_cost += INTERPRETED_RHS_NODE_COST * rhs_nodes * evaluations
        compile_cost += CONTINUOUS_COMPILE_COST
    if python_cost > compile_cost:
        return True
    return python_cost > MIN_COMPILED_COST and is_cached(trace)


def _compiled(sim: Simulator, trace: DiagramTrace, started: float) -> tuple[EngineChoice, Any]:
    from blocks.engine.compiled_runner import CompiledRunner
    from blocks.engine.trace.numba_source import build_compiled_loop

    loop = build_compiled_loop(trace)
    runner = CompiledRunner(sim, trace, loop)
    choice = EngineChoice("compiled", None, time.perf_counter() - started, loop.cache_hit)
    return choice, runner
