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
    ``compiled`` where the diagram allows it and compiling pays: the estimated cost
    of getting the compiled program (loading it when it is cached, else compiling
    it; numba's start included when numba is not running yet) is below the
    estimated saving of running it compiled (:data:`COSTS`); else ``python`` for a
    single run, else ``interpreted``.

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

import sys
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from blocks.engine.trace.diagram_trace import DiagramTrace, trace_plan
from blocks.errors import DiagramError

if TYPE_CHECKING:
    from blocks.engine.simulator import Simulator

ENGINES = ("auto", "compiled", "python", "interpreted")


@dataclass(frozen=True)
class CostModel:
    """What ``auto`` weighs: estimated CPU seconds of each engine's parts."""

    #: Generated Python: one traced node for one tick and member.
    python_node_tick: float
    #: Compiled: one traced node for one tick and member.
    compiled_node_tick: float
    #: A members run that is not compiled runs interpreted: this many times the python cost.
    members_interpreted: float
    #: A first compile of the tick programs: a fixed part (the driver, tracing, numba's start
    #: of a compile, the cache's files), a part per line of the generated functions numba
    #: compiles (:func:`~blocks.engine.trace.numba_source.compile_work`: the chunks, and each
    #: distinct shared block program once) and a part per distinct block program compiled as
    #: a function of its own (once, however many blocks run it).
    compile_fixed: float
    compile_line: float
    compile_program: float
    #: The solver's part of a first compile of a diagram with continuous blocks.
    continuous_compile: float
    #: Generated Python: one traced node of the continuous right-hand side for one
    #: evaluation (the solver's own work included), and evaluations per tick (7 a step).
    rhs_node_evaluation: float
    rhs_evaluations_per_tick: float
    #: Starting numba in a process that has not imported it: importing numba and loading a
    #: first program (numba's typing and lowering registries, and the scipy.linalg they use).
    numba_start: float
    #: Loading a cached program once numba runs.
    load_cached: float


#: Measured with ``time.process_time`` on the 2-core development machine at a load average of
#: about 5 (main after 2e3543a): Figure 1 (941 nodes, 10,001 ticks) runs in 0.20 s of CPU on the
#: python engine (2.1e-8 s a node and tick) and 0.0061 s compiled (6.5e-10); a chain of 300
#: gains 4.4e-8 and 5.6e-9; in a fresh process, preparing Figure 1's cached program takes
#: 0.7-1.1 s (importing numba 0.2-0.5 s, then its registries), a second cached program 0.03 s.
#: So a warm `blocks run figure1.yaml` from process start costs the same CPU on both engines
#: at about 40 s simulated (the model: 38 s); shorter runs are cheaper on the python engine.
#: The compile costs are first compiles, cold cache, in fresh processes with numba imported
#: (benchmarks/bench_compile_cost.py, two runs at load averages of 5 and 8; its least-squares
#: fits 0.64 s + 2.9 ms a line + 31 ms a program, and 1.15 s + 3.4 ms + 103 ms): chains of 10
#: to 10,000 gains (15 lines, 1 program) 0.5-1.6 s, of 10 to 1,000 filters (24 lines, 2
#: programs) 0.7-1.7 s, Figure 1 (447 lines) 2.0-2.7 s; the continuous Figure 1 22-33 s, of
#: which the solver 20-30 s. Update them from the same measurements when the engines change.
COSTS = CostModel(
    python_node_tick=3e-8,
    compiled_node_tick=1e-9,
    members_interpreted=20.0,
    compile_fixed=0.8,
    compile_line=3e-3,
    compile_program=0.05,
    continuous_compile=20.0,
    rhs_node_evaluation=6e-7,
    rhs_evaluations_per_tick=7.0,
    numba_start=1.0,
    load_cached=0.05,
)


@dataclass(frozen=True)
class AutoEstimate:
    """``auto``'s two estimates (CPU seconds): getting the compiled program, and what it saves.

    ``compile_s`` is compiling it, or loading it when it is cached, numba's start included
    when numba is not running yet; ``saving_s`` is the run's estimated cost on the engine
    that would run it otherwise (python, or interpreted for members) less its cost compiled.
    """

    cached: bool
    compile_s: float
    saving_s: float

    @property
    def pays(self) -> bool:
        """Whether compiling (or loading) costs less than it saves."""
        return self.compile_s < self.saving_s

    def metadata(self) -> dict[str, Any]:
        return {
            "program_cached": self.cached,
            "compile_s": self.compile_s,
            "saving_s": self.saving_s,
        }


class EngineError(DiagramError):
    """The engine asked for cannot run this diagram (the message says which block and why)."""


@dataclass
class EngineChoice:
    """The engine a run uses, why, and what preparing it cost."""

    name: str
    note: str | None = None
    prepare_s: float = 0.0
    cache_hit: bool | None = None
    #: ``auto``'s estimates, when it weighed them (a run of known length that can compile).
    estimate: AutoEstimate | None = None

    def metadata(self) -> dict[str, Any]:
        """What metadata.json records of the engine."""
        meta: dict[str, Any] = {"engine": self.name, "engine_prepare_s": self.prepare_s}
        if self.note:
            meta["engine_note"] = self.note
        if self.cache_hit is not None:
            meta["compile_cache_hit"] = self.cache_hit
        if self.estimate is not None:
            meta["engine_estimates"] = self.estimate.metadata()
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
    estimate = _estimate(sim, trace, n_ticks, not why_not) if requested == "auto" else None
    pays = estimate is not None and estimate.pays
    if pays and not why_not:
        return _compiled(sim, trace, started, estimate)
    # Said only where compiling would have paid: a short run is not slowed by it.
    note = f"not compiled: {why_not}" if pays and why_not else None
    if members is not None:
        prepare_s = time.perf_counter() - started
        return EngineChoice("interpreted", note, prepare_s, None, estimate), None
    from blocks.engine.python_runner import PythonRunner

    runner = PythonRunner(sim, trace)
    return EngineChoice("python", note, time.perf_counter() - started, None, estimate), runner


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


def _estimate(
    sim: Simulator,
    trace: DiagramTrace,
    n_ticks: int | None,
    can_compile: bool = True,
) -> AutoEstimate | None:
    """``auto``'s estimates for a run of ``n_ticks`` (None for a run of unknown length)."""
    if n_ticks is None:
        return None
    return estimate(trace, n_ticks, sim.backend.members or 1, can_compile)


def estimate(
    trace: DiagramTrace, n_ticks: int, members: int = 1, can_compile: bool = True
) -> AutoEstimate:
    """``auto``'s estimates for ``n_ticks`` of ``trace`` (of each of ``members``).

    The cache is looked at only when the diagram ``can_compile`` (numba installed, every
    block traced); looking imports no numba.
    """
    from blocks.engine.trace.numba_source import compile_work, is_cached

    costs = COSTS
    nodes = sum(len(p.program.nodes) for p in trace.programs) / max(1, len(trace.programs))
    per_node_tick = costs.python_node_tick * (costs.members_interpreted if members > 1 else 1)
    node_ticks = nodes * n_ticks * members
    saving = (per_node_tick - costs.compiled_node_tick) * node_ticks
    lines, programs = compile_work(trace) if can_compile else (nodes * len(trace.programs), 0)
    compile_cost = (
        costs.compile_fixed + costs.compile_line * lines + costs.compile_program * programs
    )
    if trace.continuous is not None:
        evaluations = costs.rhs_evaluations_per_tick * n_ticks * members
        saving += costs.rhs_node_evaluation * len(trace.continuous.rhs.program.nodes) * evaluations
        compile_cost += costs.continuous_compile
    cached = can_compile and is_cached(trace)
    if cached:
        compile_cost = costs.load_cached
    if not numba_running():
        compile_cost += costs.numba_start
    return AutoEstimate(cached, compile_cost, saving)


def numba_running() -> bool:
    """Whether this process has imported numba already (its start is then paid)."""
    return "numba" in sys.modules


def _compiled(
    sim: Simulator, trace: DiagramTrace, started: float, estimate: AutoEstimate | None = None
) -> tuple[EngineChoice, Any]:
    from blocks.engine.compiled_runner import CompiledRunner
    from blocks.engine.trace.numba_source import build_compiled_loop

    loop = build_compiled_loop(trace)
    runner = CompiledRunner(sim, trace, loop)
    prepare_s = time.perf_counter() - started
    return EngineChoice("compiled", None, prepare_s, loop.cache_hit, estimate), runner
