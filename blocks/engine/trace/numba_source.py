"""The traced tick programs as one numba function: the ``compiled`` engine.

The whole tick loop runs inside one ``@njit`` function: states and held values
are local float64 variables, recorder rows go into preallocated arrays, and
members are an outer loop, one independent run per member, with the per-member
constants in a table row; slices of members run on threads of their own (the
function releases the GIL), so single and members runs share one compilation.
Constants are arguments, so runs that differ only in parameter values share one
compiled program. No fastmath: each
node is the IEEE operation the block wrote, in its order.

The module is kept in the compile cache (:mod:`.numba_module`), named by the
SHA-256 of its text (which is the structure of the traced programs) and the
versions of numba and blocks, so a second run of the same diagram, other
parameter values included, loads it without compiling.
"""

from __future__ import annotations

import importlib.util
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from itertools import pairwise
from types import ModuleType
from typing import Any

import numpy as np

from blocks.engine.trace.array_lines import NumbaLines, numba_finite_lines
from blocks.engine.trace.diagram_trace import DiagramTrace
from blocks.engine.trace.lines import (
    ConstantTable,
    Dialect,
    TickSource,
    array_state_ranges,
    scalar_states,
    simultaneous_commit,
    tick_lines,
)
from blocks.engine.trace.numba_module import DECORATOR, is_loadable, load_numba_module

#: Values added per line of the finite check.
_CHUNK = 50

_NUMBA_FUNCTIONS = {"fabs": "math.fabs", "floor": "np.floor", "ceil": "np.ceil"}


def _numba_call(name: str, args: list[str]) -> str:
    return f"{_NUMBA_FUNCTIONS.get(name, 'math.' + name)}({', '.join(args)})"


@dataclass
class CompiledLoop:
    """A compiled tick loop and the tables it is called with.

    ``run(k0, k1, dt, X, V, N, records, counts, stop)``: X (members × states),
    V (members × values) and N (members × states, the new states of a faulty
    tick) are float64 arrays advanced in place; ``records[r]`` (members × rows ×
    width) receives recorder r's rows from k0 on, ``counts`` (members ×
    recorders) how many; ``stop`` (members × 2) the tick each member stopped at
    and its fault (0 none, -1 non-finite, g > 0 guard ``guards[g - 1]``).
    """

    source: str
    key: str
    function: Any
    shared: np.ndarray
    member: np.ndarray
    startup_table: np.ndarray  # the program of each start-up tick
    phase_table: np.ndarray  # the program of each phase of the hyperperiod
    guards: list[tuple[int, Any]]
    recorders: list[int]
    cache_hit: bool
    #: The continuous part's constants (shared, members × per-member), or None.
    continuous_constants: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def _tables(self) -> tuple[np.ndarray, np.ndarray]:
        return self.startup_table, self.phase_table

    def run(self, k0, k1, dt, X, V, N, records, counts, stop, threads: int = 1,
            solver: tuple = ()) -> None:  # fmt: skip
        """Advance every member from tick k0 towards k1 (see the class doc).

        With ``threads`` > 1 the members are cut into that many slices, each run by
        the same compiled function on a thread of its own (it releases the GIL).
        ``solver`` is, for a diagram with continuous blocks, (H, STATS, EV, EVC, EM,
        SO, SI, CA, SE, TE): each member's step size, solver counts, events, event
        count and event memory (:mod:`blocks.engine.continuous.interval`), the
        solver's float and int options, each member's carry
        (:mod:`blocks.engine.continuous.carry`), the table of the ticks that end a
        step (:mod:`blocks.engine.continuous.step_ends`) and the time events ahead.
        """
        members = X.shape[0]
        extra = self._solver_args(solver, slice(None))
        if threads <= 1 or members < 2:
            self.function(k0, k1, dt, self.shared, self.member, *self._tables, X, V, N,
                          *records, counts, stop, *extra)  # fmt: skip
            return
        bounds = np.linspace(0, members, min(threads, members) + 1).astype(int)
        slices = [slice(a, b) for a, b in pairwise(bounds)]

        def run_slice(s: slice) -> None:
            self.function(k0, k1, dt, self.shared, self.member[s], *self._tables, X[s], V[s], N[s],
                          *(r[s] for r in records), counts[s], stop[s],
                          *self._solver_args(solver, s))  # fmt: skip

        with ThreadPoolExecutor(len(slices)) as pool:
            for done in [pool.submit(run_slice, s) for s in slices]:
                done.result()

    def _solver_args(self, solver: tuple, s: slice) -> tuple:
        if self.continuous_constants is None:
            return ()
        shared, member = self.continuous_constants
        H, STATS, EV, EVC, EM, SO, SI, CA, SE, TE = solver
        return (shared, member[s], H[s], STATS[s], EV[s], EVC[s], EM[s], SO, SI, CA[s], SE, TE)


def numba_available() -> str | None:
    """None when numba is installed, else why not (looked up without importing it)."""
    if importlib.util.find_spec("numba") is None:
        return "numba is not installed (pip install numba)"
    return None


def is_cached(trace: DiagramTrace) -> bool:
    """Whether the compiled program of ``trace`` loads without compiling (it is cached)."""
    try:
        source = _source(trace)[0]
    except Exception:  # numba missing or broken: nothing is cached for it
        return False
    return is_loadable(_KIND, source, ("tick_loop",))


#: The cache entries' kind (see :func:`.numba_module.entry_name`).
_KIND = "tick_loop"


def _source(trace: DiagramTrace) -> tuple[str, ConstantTable, list, list[int]]:
    constants = ConstantTable.of(trace)
    dialect = _dialect()
    sources = [
        tick_lines(tick, p, constants, dialect, _no_opaque) for p, tick in enumerate(trace.programs)
    ]
    guards = [(p, g) for p, tick in enumerate(trace.programs) for g in tick.program.guards]
    recorders = sorted({r for tick in trace.programs for r, _ in tick.records})
    continuous = None
    if trace.continuous is not None:
        from blocks.engine.trace.continuous_source import continuous_source

        continuous = continuous_source(trace.continuous, dialect)
    source = _module(trace, constants, sources, guards, recorders, continuous)
    return source, constants, guards, recorders


def _dialect() -> Dialect:
    return Dialect(
        call=_numba_call,
        record=lambda r, comps: [
            *(f"R{r}[m, r{r}, {i}] = {c}" for i, c in enumerate(comps)),
            f"r{r} += 1",
        ],
        divide_guards=True,
        track_block=False,
        arrays=NumbaLines,
    )


def build_compiled_loop(trace: DiagramTrace) -> CompiledLoop:
    """Write (or find in the cache) and load the numba tick loop of ``trace``."""
    source, constants, guards, recorders = _source(trace)
    members = trace.plan.backend.members or 1
    shared = constants.packed_shared()
    member = constants.packed_member(members)
    continuous_constants = None
    if trace.continuous is not None:
        from blocks.engine.trace.continuous_source import continuous_source

        table = continuous_source(trace.continuous, _dialect()).constants
        continuous_constants = (table.packed_shared(), table.packed_member(members))
    loop = CompiledLoop(
        continuous_constants=continuous_constants,
        source=source,
        key="",
        function=None,
        shared=shared,
        member=member,
        startup_table=np.asarray(trace.startup_programs, dtype=np.int64),
        phase_table=np.asarray(trace.phase_programs, dtype=np.int64),
        guards=guards,
        recorders=recorders,
        cache_hit=False,
    )

    def compile_now(module: ModuleType) -> None:
        loop.function = module.tick_loop
        _compile_now(loop, trace, members)

    loaded = load_numba_module(_KIND, source, compile_now)
    loop.function, loop.key, loop.cache_hit = loaded.module.tick_loop, loaded.name, loaded.hit
    return loop


def _compile_now(loop: CompiledLoop, trace: DiagramTrace, members: int) -> None:
    """Call the loop over no ticks, so that numba compiles (or loads) it here and not later."""
    X = np.zeros((members, trace.state_count))
    V = np.zeros((members, trace.value_count))
    records = [np.zeros((members, 0, 1)) for _ in loop.recorders]
    counts = np.zeros((members, len(loop.recorders)), dtype=np.int64)
    stop = np.zeros((members, 2), dtype=np.int64)
    loop.run(
        0, 0, 1.0, X, V, X.copy(), records, counts, stop, solver=solver_buffers(trace, members)
    )


def solver_buffers(
    trace: DiagramTrace, members: int, events: int = 1, options: Any = None
) -> tuple:
    """Fresh per-member solver arrays (H, STATS, EV, EVC, EM), the options (SO, SI), fresh
    carries (CA), the step-ends table (SE) and no time events (TE), or ()."""
    if trace.continuous is None:
        return ()
    from blocks.engine.continuous.carry import carry_size
    from blocks.engine.continuous.interval import fresh_memory
    from blocks.engine.continuous.options import SolverOptions
    from blocks.engine.continuous.time_events import NO_TIME_EVENTS
    from blocks.engine.solver import METHODS

    o = options or SolverOptions()
    part = trace.continuous.part
    memory = fresh_memory(part.surfaces)
    return (
        np.zeros(members),
        np.zeros((members, 6), dtype=np.int64),  # steps, rejected, f, g, stiffness counters
        np.zeros((members, events, 3)),
        np.zeros((members, 1), dtype=np.int64),
        np.repeat(memory[np.newaxis], members, axis=0),
        np.array([o.rtol, o.atol, o.max_step]),
        np.array([METHODS[o.method], o.max_steps], dtype=np.int64),
        np.zeros((members, carry_size(part.size, part.surfaces))),
        part.ends.table(),
        NO_TIME_EVENTS,
    )


def _no_opaque(*args: Any) -> list[str]:
    raise ValueError("a compiled program has no opaque blocks")


def _module(
    trace: DiagramTrace,
    constants: ConstantTable,
    sources: list[TickSource],
    guards: list[tuple[int, Any]],
    recorders: list[int],
    continuous: Any = None,
) -> str:
    n_x, n_v = trace.state_count, trace.value_count
    rec_args = "".join(f"R{r}, " for r in recorders)
    solver_args = ""
    if continuous is not None:
        solver_args = ", CC, CP, H, STATS, EV, EVC, EM, SO, SI, CA, SE, TE"
    lines = [
        '"""A tick loop generated by blocks from a traced diagram (see blocks.engine.trace)."""',
        "import math",
        "import numpy as np",
        "",
        "",
    ]
    if continuous is not None:
        lines += [continuous.functions, ""]
    lines += [
        DECORATOR,
        f"def tick_loop(k0, k1, dt, C, P, T0, T1, X, V, N, {rec_args}CNT, STOP{solver_args}):",
        "    for m in range(X.shape[0]):",
    ]
    ranges = array_state_ranges(trace)
    body = [f"c{i} = C[{i}]" for i in range(len(constants.shared))]
    body += [f"p{i} = P[m, {i}]" for i in range(len(constants.member))]
    body += constants.array_bindings("C[{0}:{1}]", "P[m, {0}:{1}]")
    body += [f"x{i} = X[m, {i}]" for i in scalar_states(n_x, ranges)]
    body += [f"xa{lo} = X[m, {lo}:{lo + n}].copy()" for lo, n in ranges]
    body += [f"v{j} = V[m, {j}]" for j in range(n_v)]
    body += [f"r{r} = 0" for r in recorders]
    part = trace.continuous.part if continuous is not None else None
    if part is not None:
        body += [
            f"XS = np.empty({n_x})",
            f"VS = np.empty({n_v})",
            f"YC = np.empty({part.size})",
            "EMm = EM[m]",  # this member's event memory, and a copy of it as an interval began
            "EB = np.empty(EMm.shape)",
            "CAm = CA[m]",  # this member's carry, and a copy of it as an interval began
            "CB = np.empty(CAm.shape)",
            "hh = H[m]",
            "FF = np.zeros(1)",
        ]
    body += ["k = k0", "fault = 0", "while k < k1:", "    t = k * dt"]
    gid = {(p, id(g)): n + 1 for n, (p, g) in enumerate(guards)}
    single = len(sources) == 1
    if not single:
        n_startup, n_phases = len(trace.startup_programs), len(trace.phase_programs)
        body.append(f"    p = T0[k] if k < {n_startup} else T1[k % {n_phases}]")
    for p, src in enumerate(sources):
        ind = "    " if single else "        "
        if not single:
            body.append(f"    {'if' if p == 0 else 'elif'} p == {p}:")
        tick = list(src.body)
        ids = [gid[(p, id(g))] for g in trace.programs[p].program.guards]
        for g, name in reversed(list(zip(ids, src.guards, strict=True))):
            tick += [f"if {name}:", f"    fault = {g}"]
        tick.append("acc = 0.0")
        for i in range(0, len(src.checked), _CHUNK):
            tick.append(f"acc += {' + '.join(src.checked[i : i + _CHUNK])}")
        for ref in src.checked_arrays:
            tick += numba_finite_lines(ref)
        tick += src.writes  # this tick's outputs, kept whether it faults or not
        tick.append("if fault != 0 or not math.isfinite(acc):")
        tick += [f"    N[m, {i}] = {name}" for i, name in src.commits]
        for i, r in src.array_commits:  # (a loop: numba compiles a slice assignment slowly)
            tick += [f"    for _e in range({r.size}):"]
            tick += [f"        N[m, {i} + _e] = {r.element('_e')}"]
        tick += ["    if fault == 0:", "        fault = -1", "    break"]
        if part is not None:
            tick += _integration_lines(trace, src.commits, scalar_states(n_x, ranges))
        tick += simultaneous_commit(src.commits, src.array_commits)
        if part is not None:
            tick += [f"x{i} = XS[{i}]" for i in _continuous_components(trace)]
            tick += [f"x{i} = YC[{j}]" for j, i in enumerate(part.y_index)]
        body += [ind + line for line in tick]
    body.append("    k += 1")
    if part is not None:
        body.append("H[m] = hh")
    body += [f"X[m, {i}] = x{i}" for i in scalar_states(n_x, ranges)]
    for lo, n in ranges:
        body += [f"for _e in range({n}):", f"    X[m, {lo} + _e] = xa{lo}[_e]"]
    body += [f"V[m, {j}] = v{j}" for j in range(n_v)]
    body += [f"CNT[m, {n}] = r{r}" for n, r in enumerate(recorders)]
    body += ["STOP[m, 0] = k", "STOP[m, 1] = fault"]
    lines += ["        " + line for line in body]
    return "\n".join(lines) + "\n"


def _integration_lines(
    trace: DiagramTrace, commits: list[tuple[int, str]], scalars: list[int]
) -> list[str]:
    """The solver's interval after a tick: from the tick's new states to the next tick.

    It starts afresh (``rs``) where the schedule says the part's inputs change at this
    tick or the tick changed a continuous block's state; ``tn`` is the next tick at
    which a step must end (:mod:`blocks.engine.continuous.step_ends`). ``scalars`` are
    the flat states held as scalars; the continuous part reads no array state (those
    are discrete blocks'), so XS leaves them out.
    """
    part = trace.continuous.part
    n_v = trace.value_count
    ends = f"SE, {len(trace.startup_programs)}, {len(trace.phase_programs)}"
    new = dict(commits)
    lines = [f"XS[{i}] = {new.get(i, f'x{i}')}" for i in scalars]
    lines += [f"VS[{j}] = v{j}" for j in range(n_v)]
    lines += [f"YC[{j}] = XS[{i}]" for j, i in enumerate(part.y_index)]
    lines.append(f"rs = 1 if next_end_tick(k, {ends}) == k else 0")
    # A continuous block's update that is not the identity may change its state at a tick.
    comps = _continuous_components(trace)
    changed = [f"XS[{i}] != x{i}" for i in comps if new.get(i, f"x{i}") != f"x{i}"]
    if changed:
        lines += [f"if {' or '.join(changed)}:", "    rs = 1"]
    lines += [
        f"ne = next_end_tick(k + 1, {ends})",
        "tn = ne * dt if ne >= 0 else np.inf",
        "EB[:, :] = EMm",
        "CB[:] = CAm",
        "st, tr, hn = integrate_interval(SI[0], t, (k + 1) * dt, YC, hh, (XS, VS, CC, CP[m], FF),",
        "    SO[0], SO[1], SO[2], STATS[m], SI[1], EV[m], EVC[m], EMm, CAm, rs, tn, TE)",
        "if st != 0 or FF[0] != 0.0:",  # H, EM, CA keep what this interval began with
        "    EMm[:, :] = EB",
        "    CAm[:] = CB",
        *(f"    N[m, {i}] = {name}" for i, name in commits),
        "    fault = -2",
        "    break",
        "hh = hn",
    ]
    return lines


def _continuous_components(trace: DiagramTrace) -> list[int]:
    """Flat state indices of every component of the continuous blocks (modes included)."""
    part = trace.continuous.part
    out: list[int] = []
    for b in part.blocks:
        out += range(b.state_offset, b.state_offset + trace.state_widths[b.index])
    return out
