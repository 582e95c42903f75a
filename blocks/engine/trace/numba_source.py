"""The traced tick programs as numba functions: the ``compiled`` engine.

numba's compile time grows faster than the function it compiles (type inference,
lowering and LLVM passes over one function holding a whole diagram took minutes
for a thousand blocks), so no generated function here grows with the diagram:

* the tick programs are cut into block programs (:mod:`.block_programs`); a
  block program that the diagram runs often (a thousand gains) is one function of
  its structure alone, ``block(t, F, C, I, o)``, in a module of its own, kept in the
  compile cache under the SHA-256 of its text, so it is compiled once for all its
  instances, and a second diagram that has it loads it;
* the others are written out, one after the other, in *chunks* of straight-line
  code of at most :data:`CHUNK_LINES` lines (their frame positions written in);
* ``tick_loop`` runs each tick as a table of calls of those functions (which one,
  its index row), choosing among at most :data:`FAN_OUT` at a time
  (``pick_<lo>_<hi>`` functions choose among more).

Members are an outer loop, one independent run per member with its own frame
(states, held values, constants; :class:`~.block_programs.Frame`; the constant
arrays all members share are one table, ``C``), and each
tick copies its snapshots, runs its calls (outputs, then updates), logs the
recorders (the updates wrote no output), checks that no guard held and every
value is finite, integrates the continuous part when there is one, and commits
the new states. Slices of members run on threads of their own (the functions
release the GIL).

Constants are values in the frame (and ``C``), so runs that differ only in parameter
values share every compiled function. Array values are loops over runs of positions
(:mod:`.array_lines`, as for the other generators). No fastmath: each node is the IEEE operation the
block wrote, in its order (:func:`~.lines.node_lines` writes it, as for the
Python engine). The functions reach the frame and ``C`` through pointers to their
data, not as numba arrays: LLVM's SROA pass takes time quadratic in the uses of an
array within a function. Once the driver's machine code is cached it holds
every function it calls, so a cached run loads it alone.
"""

from __future__ import annotations

import importlib.util
import weakref
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from itertools import pairwise
from types import ModuleType
from typing import Any

import numpy as np

from blocks.engine.trace.array_lines import NumbaLines
from blocks.engine.trace.block_programs import (
    ARGUMENTS,
    CutTrace,
    Frame,
    Group,
    TickCut,
    cut_trace,
    function_source,
)
from blocks.engine.trace.diagram_trace import DiagramTrace
from blocks.engine.trace.lines import Dialect
from blocks.engine.trace.numba_module import DECORATOR, is_loadable, load_numba_module

_NUMBA_FUNCTIONS = {"fabs": "math.fabs", "floor": "np.floor", "ceil": "np.ceil"}

#: The decorator of the functions only compiled code calls (no Python wrapper to build).
INNER_DECORATOR = (
    "@njit(nogil=True, error_model='numpy', no_cpython_wrapper=True, no_cfunc_wrapper=True)"
)

#: The most functions one function chooses among (more make a tree of ``pick`` functions).
FAN_OUT = 32

#: The most lines (nodes, reads and writes) of block programs in one chunk.
CHUNK_LINES = 1500

#: A block program is compiled as a function of its own when the lines its instances
#: would take written out, less this many instances' worth, exceed SHARE_LINES: a
#: function costs about as much to compile as that many lines.
SHARE_INSTANCES, SHARE_LINES = 2, 24

#: The cache entries' kinds (see :func:`.numba_module.entry_name`).
_KIND = "tick_loop"
_BLOCK_KIND = "block"

#: The columns of the table of tick programs: where each part of a tick is in ``I``.
_CALLS, _SNAPSHOTS, _COMMITS, _RECORDS = 0, 2, 4, 6
_COLUMNS = 8


def _numba_call(name: str, args: list[str]) -> str:
    return f"{_NUMBA_FUNCTIONS.get(name, 'math.' + name)}({', '.join(args)})"


@dataclass
class CompiledLoop:
    """A compiled tick loop and the tables it is called with.

    ``run(k0, k1, dt, X, V, N, records, counts, stop)``: X (members × states),
    V (members × values) and N (members × states, the new states of a faulty
    tick) are float64 arrays advanced in place; ``records[r]`` (members × rows ×
    width, from :meth:`record_buffers`) receives recorder r's rows from k0 on,
    ``counts`` (members × recorders) how many; ``stop`` (members × 2) the tick
    each member stopped at and its fault (0 none, -1 a value not finite, -2 the
    continuous part's, -3 a guard held; the interpreted replay of the tick names it).
    """

    source: str
    key: str
    function: Any
    shared: np.ndarray  # the frame's shared scalar constants
    member: np.ndarray  # the frame's per-member constants (members × scalars, array elements)
    arrays: np.ndarray  # C: the shared constant arrays, one after the other
    index: np.ndarray  # index rows, call tables and the rest (I)
    frame: Frame
    recorders: list[int]
    record_widths: list[int]  # components of each recorder's rows
    cache_hit: bool
    #: The continuous part's constants (shared, members × per-member), or None.
    continuous_constants: tuple[np.ndarray, np.ndarray] | None = None
    #: The block programs compiled as functions of their own, and how many of them
    #: were compiled (not loaded from the cache) to build this loop.
    shared_programs: int = 0
    compiled_programs: int = 0
    #: The chunks of straight-line block programs.
    chunks: int = 0
    #: The cache entries of the shared block programs.
    program_keys: list[str] = field(default_factory=list)
    #: The trace cut into block programs (what the functions were written from).
    cut: CutTrace | None = None

    def record_buffers(self, members: int, rows: list[int]) -> RecordBuffers:
        """Empty row buffers for each recorder: ``rows[r]`` rows for each member."""
        widths = [self.record_widths[r] for r in range(len(self.recorders))]
        return RecordBuffers.empty(members, rows, widths)

    def run(self, k0, k1, dt, X, V, N, records, counts, stop, threads: int = 1,
            solver: tuple = ()) -> None:  # fmt: skip
        """Advance every member from tick k0 towards k1 (see the class doc).

        ``records`` is :meth:`record_buffers`'s. With ``threads`` > 1 the members are
        cut into that many slices, each run by the same compiled function on a
        thread of its own (it releases the GIL). ``solver`` is, for a diagram with
        continuous blocks, (H, STATS, EV, EVC, EM, SO, SI, CY, SE, TE): each member's
        step size, solver counts, events, event count and event memory
        (:mod:`blocks.engine.continuous.interval`), the solver's float and int
        options, each member's carry (:mod:`blocks.engine.continuous.carry`), the
        table of the ticks that end a step (:mod:`blocks.engine.continuous.step_ends`)
        and the time events ahead.
        """
        members = X.shape[0]
        frame = self.frame
        frames = np.empty((members, frame.size))
        n_x, n_v, v0 = frame.state_count, frame.value_count, frame.values_at
        frames[:, :n_x] = X
        frames[:, n_x : 2 * n_x] = X
        frames[:, v0 : v0 + n_v] = V
        frames[:, frame.shared_at : frame.member_at] = self.shared
        frames[:, frame.member_at : frame.scratch_at] = self.member
        status = np.zeros((members, 2 + len(self.recorders)), dtype=np.int64)
        status[:, 2:] = counts
        fixed = (self.index, frames, self.arrays, records.flat, records.layout, status)
        extra = self._solver_args(solver)
        bounds = np.linspace(0, members, max(1, min(threads, members)) + 1).astype(int)
        if len(bounds) == 2:
            self.function(k0, k1, dt, 0, members, *fixed, *extra)
        else:
            with ThreadPoolExecutor(len(bounds) - 1) as pool:
                runs = [pool.submit(self.function, k0, k1, dt, int(a), int(b), *fixed, *extra)
                        for a, b in pairwise(bounds)]  # fmt: skip
                for done in runs:
                    done.result()
        X[:] = frames[:, :n_x]
        V[:] = frames[:, v0 : v0 + n_v]
        N[:] = frames[:, n_x : 2 * n_x]
        stop[:] = status[:, :2]
        counts[:] = status[:, 2:]

    def _solver_args(self, solver: tuple) -> tuple:
        if self.continuous_constants is None:
            return ()
        shared, member = self.continuous_constants
        return (shared, member, *solver)


@dataclass
class RecordBuffers:
    """The row buffers of a call of the compiled loop: one flat array, seen per recorder.

    ``arrays[r]`` (members × rows × width) is recorder r's part of ``flat``;
    ``layout`` gives the loop, per recorder, where its part starts, its length per
    member and its width.
    """

    flat: np.ndarray
    layout: np.ndarray
    arrays: list[np.ndarray]

    @classmethod
    def empty(cls, members: int, rows: list[int], widths: list[int]) -> RecordBuffers:
        sizes = [members * n * w for n, w in zip(rows, widths, strict=True)]
        # Every row kept is written by the loop: no need to zero the buffers.
        flat = np.empty(sum(sizes))
        layout, arrays, start = [], [], 0
        for n, w, size in zip(rows, widths, sizes, strict=True):
            layout += [start, n * w, w]
            arrays.append(flat[start : start + size].reshape(members, n, w))
            start += size
        return cls(flat, np.asarray(layout, dtype=np.int64), arrays)

    def __getitem__(self, r: int) -> np.ndarray:
        return self.arrays[r]

    def __len__(self) -> int:
        return len(self.arrays)


def numba_available() -> str | None:
    """None when numba is installed, else why not (looked up without importing it)."""
    if importlib.util.find_spec("numba") is None:
        return "numba is not installed (pip install numba)"
    return None


def is_cached(trace: DiagramTrace) -> bool:
    """Whether the compiled program of ``trace`` loads without compiling (it is cached)."""
    try:
        source = _sources_of(trace).driver
    except Exception:  # numba missing or broken: nothing is cached for it
        return False
    return is_loadable(_KIND, source, ("tick_loop",))


def compile_work(trace: DiagramTrace) -> tuple[int, int]:
    """What a first compile of ``trace`` costs beyond the driver's fixed part: the lines of
    the functions numba compiles for it (its chunks, and each distinct shared block program
    once, however many blocks run it), and how many distinct block programs it compiles as
    functions of their own. A trace that cannot compile (an opaque block) counts its nodes."""
    if trace.opaque:
        return sum(len(p.program.nodes) for p in trace.programs), 0
    sources = _sources_of(trace)
    lines = sources.chunk_lines + sum(text.count("\n") for text in sources.shared)
    return lines, len(sources.shared)


#: The sources of the traces met lately, by trace (``auto`` and the build both ask).
_SOURCES: dict[int, tuple[Any, _Sources]] = {}


def _sources_of(trace: DiagramTrace) -> _Sources:
    """:func:`_sources` of ``trace``, written once while the trace lives."""
    held = _SOURCES.get(id(trace))
    if held is not None and held[0]() is trace:
        return held[1]
    sources = _sources(trace)
    key = id(trace)
    _SOURCES[key] = (weakref.ref(trace, lambda _ref: _SOURCES.pop(key, None)), sources)
    return sources


@dataclass
class _Sources:
    """The generated modules of a trace: one per shared block program, and the driver."""

    cut: CutTrace
    blocks: list[str]
    driver: str
    #: The driver's functions the tick loop calls (chunks, pickers), each after its callees.
    callees: list[str]
    index: np.ndarray
    chunks: int
    shared: list[str]  # the texts of the shared block programs' functions
    continuous: Any = None  # the continuous part's ContinuousSource, or None
    chunk_lines: int = 0  # the lines of the chunks' functions

    @property
    def text(self) -> str:
        """Every module's text, the block programs first: what the run compiles."""
        return "\n\n".join([*self.blocks, self.driver])


def _sources(trace: DiagramTrace) -> _Sources:
    dialect = _dialect()
    cut = cut_trace(trace, dialect)
    continuous = None
    if trace.continuous is not None:
        from blocks.engine.trace.continuous_source import continuous_source

        continuous = continuous_source(trace.continuous, dialect)
    shared = _shared_programs(cut)
    plan = _CallPlan(cut, shared)
    index = plan.table(trace)
    names = [f"block_{i}" for i in range(len(shared))] + [
        f"chunk_{j}" for j in range(len(plan.chunks))
    ]
    lines = [
        '"""A tick loop generated by blocks from a traced diagram (see blocks.engine.trace)."""',
        "import math",
        "import numpy as np",
        "",
        "",
    ]
    if continuous is not None:
        lines += [continuous.functions, ""]
    for j, text in enumerate(plan.chunks):
        lines += [INNER_DECORATOR, text.replace("def chunk(", f"def chunk_{j}("), ""]
    pickers, picker_names = _pickers(names, 0, len(names))
    lines += pickers
    lines += _tick_loop(trace, cut, names, plan.continuous_parts, continuous is not None)
    driver = "\n".join(lines) + "\n"
    blocks = [_block_module(key) for key in shared]
    callees = [f"chunk_{j}" for j in range(len(plan.chunks))] + picker_names
    chunk_lines = sum(text.count("\n") for text in plan.chunks)
    return _Sources(cut, blocks, driver, callees, index, len(plan.chunks), shared, continuous,
                    chunk_lines)  # fmt: skip


def _dialect() -> Dialect:
    return Dialect(
        call=_numba_call,
        record=lambda r, comps: [],  # unused: the driver logs the recorders from the frame
        divide_guards=True,
        track_block=False,
        arrays=NumbaLines,
    )


def _shared_programs(cut: CutTrace) -> list[str]:
    """The block programs compiled as functions of their own (their texts), in order met."""
    count = Counter(g.key for tick in cut.ticks for g in tick.groups)
    size = {g.key: g.size for tick in cut.ticks for g in tick.groups}
    return [
        key
        for key in count
        if count[key] >= SHARE_INSTANCES
        and (count[key] - SHARE_INSTANCES) * size[key] >= SHARE_LINES
    ]


class _CallPlan:
    """Every tick program as a table of calls: of shared block programs and of chunks."""

    def __init__(self, cut: CutTrace, shared: list[str]) -> None:
        self.cut = cut
        self.program_of = {key: i for i, key in enumerate(shared)}
        self.chunks: list[str] = []
        self.calls: list[list[tuple[int, list[int]]]] = []  # (callee, index row)
        for tick in cut.ticks:
            calls: list[tuple[int, list[int]]] = []
            pending: list[Group] = []
            for group in tick.groups:  # the outputs, then the updates
                if group.key in self.program_of:
                    self._flush(tick, pending, calls)
                    calls.append((self.program_of[group.key], group.row))
                    continue
                if pending and sum(g.size for g in pending) + group.size > CHUNK_LINES:
                    self._flush(tick, pending, calls)
                pending.append(group)
            self._flush(tick, pending, calls)
            self.calls.append(calls)
        self.continuous_parts: dict[str, tuple[int, int]] = {}

    def _flush(self, tick: TickCut, pending: list[Group], calls: list) -> None:
        """Write the pending block programs as a chunk and call it."""
        if not pending:
            return
        calls.append((len(self.program_of) + len(self.chunks), []))
        self.chunks.append(function_source("chunk", tick.inline(pending)))
        pending.clear()

    def table(self, trace: DiagramTrace) -> np.ndarray:
        """The index table ``I`` of the driver: everything it reads but the frame.

        First, per tick program, the [start, end) of its calls, its snapshots, its
        commits and its recorders (:data:`_COLUMNS` numbers); then the program of
        each start-up tick and of each phase of the hyperperiod; then every call's
        index row, and the parts: the calls (callee, row offset), the snapshots
        (from, to), the commits ((first flat state index, count) runs), the recorders (recorder,
        [start, end) of the frame positions of its components), and the continuous
        part's tables.
        """
        cut = self.cut
        programs = len(cut.ticks)
        index: list[int] = [0] * (_COLUMNS * programs)
        index += [*trace.startup_programs, *trace.phase_programs]

        def part(values: list[int]) -> tuple[int, int]:
            start = len(index)
            index.extend(values)
            return start, len(index)

        for p, (tick, calls) in enumerate(zip(cut.ticks, self.calls, strict=True)):
            rows = [i for callee, row in calls for i in (callee, part(row)[0])]
            logged = [(r, part(positions)) for r, positions in cut.records[p]]
            spans = (
                part(rows),
                part([i for ab in tick.snapshots for i in ab]),
                part([i for run in tick.commits for i in run]),
                part([i for r, (a, b) in logged for i in (r, a, b)]),
            )
            index[_COLUMNS * p : _COLUMNS * (p + 1)] = [i for span in spans for i in span]
        if trace.continuous is not None:
            self.continuous_parts["y_index"] = part(list(trace.continuous.part.y_index))
            self.continuous_parts["continuous"] = part(_continuous_components(trace))
        return np.asarray(index, dtype=np.int64)


def _block_module(function: str) -> str:
    return "\n".join(
        [
            '"""A block program generated by blocks (see blocks.engine.trace.block_programs)."""',
            "import math",
            "import numpy as np",
            "",
            "",
            INNER_DECORATOR,
            function,
        ]
    )


def build_compiled_loop(trace: DiagramTrace) -> CompiledLoop:
    """Write (or find in the cache) and load the numba functions of ``trace``."""
    sources = _sources_of(trace)
    cut = sources.cut
    members = trace.plan.backend.members or 1
    continuous_constants = None
    if sources.continuous is not None:
        table = sources.continuous.constants
        continuous_constants = (table.packed_shared(), table.packed_member(members))
    loop = CompiledLoop(
        continuous_constants=continuous_constants,
        source=sources.text,
        key="",
        function=None,
        shared=cut.shared(),
        member=cut.member(members),
        arrays=cut.arrays(),
        index=sources.index,
        frame=cut.frame,
        recorders=cut.recorders,
        record_widths=[len(positions) for positions in _record_positions(cut)],
        cache_hit=False,
        shared_programs=len(sources.blocks),
        chunks=sources.chunks,
        cut=cut,
    )
    driver_cached = is_loadable(_KIND, sources.driver, ("tick_loop",))

    def compile_now(module: ModuleType) -> None:
        loop.function = module.tick_loop
        if not driver_cached:
            _bind_callees(module, sources, loop)
        try:
            _compile_now(loop, trace, members)
        except Exception:
            if not driver_cached:
                raise
            # The driver's machine code was sealed but numba did not take it (another
            # CPU's, say): it compiles, and what it calls must be there for that.
            _bind_callees(module, sources, loop)
            _compile_now(loop, trace, members)

    loaded = load_numba_module(_KIND, sources.driver, compile_now)
    loop.function, loop.key, loop.cache_hit = loaded.module.tick_loop, loaded.name, loaded.hit
    return loop


def _record_positions(cut: CutTrace) -> list[list[int]]:
    """The frame positions of each recorder's components (the same at every tick it logs)."""
    positions: dict[int, list[int]] = {}
    for logged in cut.records:
        for r, at in logged:
            positions.setdefault(r, at)
    return [positions[r] for r in range(len(cut.recorders))]


def _arguments(picker: bool = False) -> tuple:
    """The numba types of a block program's, chunk's or (``picker``) pick function's arguments."""
    from numba import types

    floats = types.CPointer(types.float64)
    own = (types.float64, floats, floats, types.CPointer(types.int64), types.int64)
    return (types.int64, *own) if picker else own


def _bind_callees(module: ModuleType, sources: _Sources, loop: CompiledLoop) -> None:
    """Load (compiling what the cache lacks) every function the tick loop calls, and bind
    ``call_<name>`` in ``module`` to a direct call of each (see :func:`_static_call`)."""
    keys, compiled = [], 0
    for i, text in enumerate(sources.blocks):
        loaded = load_numba_module(_BLOCK_KIND, text, _compile_block)
        setattr(module, f"call_block_{i}", _static_call(loaded.module.block, _arguments()))
        keys.append(loaded.name)
        compiled += not loaded.hit
    loop.program_keys, loop.compiled_programs = keys, compiled
    for name in sources.callees:  # each after those it calls
        arguments = _arguments(picker=name.startswith("pick_"))
        function = getattr(module, name)
        if arguments not in function.overloads:
            function.compile(arguments)
        setattr(module, f"call_{name}", _static_call(function, arguments))
    module.address, module.shift = _address(), _shift()


def _compile_block(module: ModuleType) -> None:
    """Compile (or load) a block program for its one signature, and allow no other."""
    module.shift = _shift()
    function = module.block
    if _arguments() not in function.overloads:
        function.compile(_arguments())
    function.disable_compile()


def _static_call(function: Any, arguments: tuple) -> Any:
    """A numba intrinsic that calls ``function``, compiled for ``arguments``, directly.

    A jitted function that calls another by its global name has numba lower the
    callee's dispatcher as an address; compiled at ``NUMBA_OPT=0`` the dead
    address stays in the machine code, and numba then refuses to cache it. The
    intrinsic emits the call of the compiled function alone (as numba's own call
    of a compiled function does) and links its machine code in.
    """
    from numba.core.imputils import user_function
    from numba.extending import intrinsic

    compiled = function.overloads[arguments]
    call = user_function(compiled.fndesc, [compiled.library])

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        context.add_linking_libs([compiled.library])
        return call(context, builder, signature, args)

    # numba reads the typer's parameters as the intrinsic's: one each, no *args.
    if len(arguments) == 5:

        def typer(context: Any, a: Any, b: Any, c: Any, d: Any, e: Any) -> Any:
            return compiled.signature, codegen

    else:

        def typer(context: Any, a: Any, b: Any, c: Any, d: Any, e: Any, f: Any) -> Any:
            return compiled.signature, codegen

    typer.__name__ = f"call_{function.__name__}"
    return intrinsic(typer)


_ADDRESS: list[Any] = []
_SHIFT: list[Any] = []


def _shift() -> Any:
    """A numba intrinsic: ``shift(p, k)``, the pointer ``k`` elements past pointer ``p`` (made
    once): where a block program's array starts in the frame or the constant arrays."""
    if not _SHIFT:
        from numba import types
        from numba.extending import intrinsic

        def shift(context: Any, pointer: Any, k: Any) -> Any:
            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                return builder.gep(args[0], [args[1]])

            return pointer(pointer, types.intp), codegen

        _SHIFT.append(intrinsic(shift))
    return _SHIFT[0]


def _address() -> Any:
    """A numba intrinsic: ``address(array, k)``, the pointer to element k of a contiguous
    array's data (made once)."""
    if not _ADDRESS:
        from numba import types
        from numba.extending import intrinsic

        def address(context: Any, array: Any, k: Any) -> Any:
            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                data = context.make_array(array)(context, builder, args[0]).data
                return builder.gep(data, [args[1]])

            return types.CPointer(array.dtype)(array, types.intp), codegen

        _ADDRESS.append(intrinsic(address))
    return _ADDRESS[0]


def _compile_now(loop: CompiledLoop, trace: DiagramTrace, members: int) -> None:
    """Call the loop over no ticks, so that numba compiles (or loads) it here and not later."""
    X = np.zeros((members, trace.state_count))
    V = np.zeros((members, trace.value_count))
    records = loop.record_buffers(members, [0] * len(loop.recorders))
    counts = np.zeros((members, len(loop.recorders)), dtype=np.int64)
    stop = np.zeros((members, 2), dtype=np.int64)
    loop.run(
        0, 0, 1.0, X, V, X.copy(), records, counts, stop, solver=solver_buffers(trace, members)
    )


def solver_buffers(
    trace: DiagramTrace, members: int, events: int = 1, options: Any = None
) -> tuple:
    """Fresh per-member solver arrays (H, STATS, EV, EVC, EM), the options (SO, SI), fresh
    carries (CY), the step-ends table (SE) and no time events (TE), or ()."""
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


# -- the driver module ----------------------------------------------------------------------------


def _spans(lo: int, hi: int) -> list[tuple[int, int]]:
    """[lo, hi) cut into at most FAN_OUT consecutive spans (single functions when few)."""
    size = 1
    while (hi - lo + size - 1) // size > FAN_OUT:
        size *= FAN_OUT
    return [(a, min(a + size, hi)) for a in range(lo, hi, size)]


def _choose(
    names: list[str], lo: int, hi: int, assign: str, arguments: str = "t, F, Cp, Ip, o"
) -> list[str]:
    """Lines that call function ``f`` (one of ``names[lo:hi]``) and ``assign`` its result."""
    spans = _spans(lo, hi)
    lines = []
    for n, (a, b) in enumerate(spans):
        if b - a == 1:
            call = f"call_{names[a]}({arguments})"
        else:
            call = f"call_pick_{a}_{b}(f, {arguments})"
        if n == len(spans) - 1:
            lines += (["else:"] if n else []) + [("    " if n else "") + assign + call]
        else:
            test = f"f == {a}" if b - a == 1 else f"f < {b}"
            lines += [f"{'if' if n == 0 else 'elif'} {test}:", f"    {assign}{call}"]
    return lines


def _pickers(names: list[str], lo: int, hi: int) -> tuple[list[str], list[str]]:
    """The ``pick_<a>_<b>`` functions that :func:`_choose` of [lo, hi) calls, and their
    names, each after the pickers it calls."""
    lines: list[str] = []
    picked: list[str] = []
    for a, b in _spans(lo, hi) if hi - lo > 1 else []:
        if b - a == 1:
            continue
        inner, inner_names = _pickers(names, a, b)
        lines += inner
        picked += inner_names
        lines += [INNER_DECORATOR, f"def pick_{a}_{b}(f, {ARGUMENTS}):"]
        lines += ["    " + line for line in _choose(names, a, b, "return ", ARGUMENTS)]
        lines += ["", ""]
        picked.append(f"pick_{a}_{b}")
    return lines, picked


def _tick_loop(
    trace: DiagramTrace, cut: CutTrace, names: list[str], parts: dict, continuous: bool
) -> list[str]:
    """``tick_loop(k0, k1, dt, m0, m1, I, W, CA, RB, RL, S, ...)``: members m0 to m1 from
    tick k0 towards k1.

    ``W`` holds every member's frame (members × frame size), ``CA`` the shared constant
    arrays (``C`` of the block programs), ``RB`` the recorders' rows
    as :class:`RecordBuffers` lays them out (``RL``), ``S`` per member the tick it
    stopped at, its fault and each recorder's row count; everything is read and
    written through pointers (see the module doc).
    """
    frame = cut.frame
    n_x, n_v = frame.state_count, frame.value_count
    n_status = 2 + len(cut.recorders)
    solver_args = ", CC, CP, H, STATS, EV, EVC, EM, SO, SI, CY, SE, TE" if continuous else ""
    lines = [
        DECORATOR,
        f"def tick_loop(k0, k1, dt, m0, m1, I, W, CA, RB, RL, S{solver_args}):",
        "    Ip = address(I, 0)",
        "    Cp = address(CA, 0)",
    ]
    if cut.recorders:
        lines.append("    Lp = address(RL, 0)")
    body = [f"F = address(W, m * {frame.size})", f"Sm = address(S, m * {n_status})"]
    part = trace.continuous.part if continuous else None
    if part is not None:
        body += [
            f"XS = np.empty({n_x})",
            f"VS = np.empty({n_v})",
            f"YC = np.empty({part.size})",
            "EMm = EM[m]",  # this member's event memory, and a copy of it as an interval began
            "EB = np.empty(EMm.shape)",
            "CYm = CY[m]",  # this member's carry, and a copy of it as an interval began
            "CB = np.empty(CYm.shape)",
            "hh = H[m]",
            "FF = np.zeros(1)",
        ]
    body += ["k = k0", "fault = 0", "while k < k1:", "    t = k * dt"]
    programs = len(cut.ticks)
    if programs == 1:
        body.append("    p = 0")
    else:
        n_startup, n_phases = len(trace.startup_programs), len(trace.phase_programs)
        startup, phases = _COLUMNS * programs, _COLUMNS * programs + n_startup
        body.append(
            f"    p = Ip[{startup} + k] if k < {n_startup} else Ip[{phases} + k % {n_phases}]"
        )
    row = f"{_COLUMNS} * p"
    tick = [
        f"for q in range(Ip[{row} + {_SNAPSHOTS}], Ip[{row} + {_SNAPSHOTS + 1}], 2):",
        "    F[Ip[q + 1]] = F[Ip[q]]",
        "acc = 0.0",
    ]
    if names:
        tick += [
            f"for q in range(Ip[{row} + {_CALLS}], Ip[{row} + {_CALLS + 1}], 2):",
            "    f = Ip[q]",
            "    o = Ip[q + 1]",
            *("    " + line for line in _choose(names, 0, len(names), "a, h = ")),
            "    acc += a",
            "    if h:",
            "        fault = -3",
        ]
    # The recorders log after every output; the updates wrote no output.
    tick += _record_lines(bool(cut.recorders), row)
    tick += [
        "if fault != 0 or not math.isfinite(acc):",
        "    if fault == 0:",
        "        fault = -1",
        "    break",
    ]
    commits = f"range(Ip[{row} + {_COMMITS}], Ip[{row} + {_COMMITS + 1}], 2)"
    if part is not None:
        tick += _integration_lines(trace, frame, parts, commits)
    tick += [f"for q in {commits}:", "    for i in range(Ip[q], Ip[q] + Ip[q + 1]):",
             f"        F[i] = F[{n_x} + i]"]  # fmt: skip
    if part is not None:
        lo, hi = parts["continuous"]
        y_lo, y_hi = parts["y_index"]
        tick += [
            f"for q in range({lo}, {hi}):",
            "    F[Ip[q]] = XS[Ip[q]]",
            f"for j in range({y_hi - y_lo}):",
            f"    F[Ip[{y_lo} + j]] = YC[j]",
        ]
    body += ["    " + line for line in tick]
    body.append("    k += 1")
    if part is not None:
        body.append("H[m] = hh")
    body += ["Sm[0] = k", "Sm[1] = fault"]
    lines.append("    for m in range(m0, m1):")
    lines += ["        " + line for line in body]
    return lines


def _record_lines(any_recorder: bool, row: str) -> list[str]:
    """The rows of the recorders that log at the tick (row ``row`` of the table)."""
    if not any_recorder:
        return []
    return [
        f"for s in range(Ip[{row} + {_RECORDS}], Ip[{row} + {_RECORDS + 1}], 3):",
        "    r = Ip[s]",
        "    n = Sm[2 + r]",
        "    log = address(RB, Lp[3 * r] + m * Lp[3 * r + 1] + n * Lp[3 * r + 2])",
        "    for i in range(Ip[s + 2] - Ip[s + 1]):",
        "        log[i] = F[Ip[Ip[s + 1] + i]]",
        "    Sm[2 + r] = n + 1",
    ]


def _integration_lines(trace: DiagramTrace, frame: Frame, parts: dict, commits: str) -> list[str]:
    """The solver's interval after a tick: from the tick's new states to the next tick.

    It starts afresh (``rs``) where the schedule says the part's inputs change at this
    tick or the tick changed a continuous block's state (XS, the new states, against the
    frame's, which the commits have not changed yet); ``tn`` is the next tick at which a
    step must end (:mod:`blocks.engine.continuous.step_ends`).
    """
    n_x, n_v = frame.state_count, frame.value_count
    y_lo, y_hi = parts["y_index"]
    lo, hi = parts["continuous"]
    ends = f"SE, {len(trace.startup_programs)}, {len(trace.phase_programs)}"
    return [
        f"for i in range({n_x}):",
        "    XS[i] = F[i]",
        f"for q in {commits}:",
        "    for i in range(Ip[q], Ip[q] + Ip[q + 1]):",
        f"        XS[i] = F[{n_x} + i]",
        f"for j in range({n_v}):",
        f"    VS[j] = F[{frame.values_at} + j]",
        f"for j in range({y_hi - y_lo}):",
        f"    YC[j] = XS[Ip[{y_lo} + j]]",
        f"rs = 1 if next_end_tick(k, {ends}) == k else 0",
        f"for q in range({lo}, {hi}):",
        "    if XS[Ip[q]] != F[Ip[q]]:",
        "        rs = 1",
        f"ne = next_end_tick(k + 1, {ends})",
        "tn = ne * dt if ne >= 0 else np.inf",
        "EB[:, :] = EMm",
        "CB[:] = CYm",
        "st, tr, hn = integrate_interval(SI[0], t, (k + 1) * dt, YC, hh, (XS, VS, CC, CP[m], FF),",
        "    SO[0], SO[1], SO[2], STATS[m], SI[1], EV[m], EVC[m], EMm, CYm, rs, tn, TE)",
        "if st != 0 or FF[0] != 0.0:",  # H, EM and CY keep what this interval began with
        "    EMm[:, :] = EB",
        "    CYm[:] = CB",
        "    fault = -2",
        "    break",
        "hh = hn",
    ]


def _continuous_components(trace: DiagramTrace) -> list[int]:
    """Flat state indices of every component of the continuous blocks (modes included)."""
    part = trace.continuous.part
    out: list[int] = []
    for b in part.blocks:
        out += range(b.state_offset, b.state_offset + trace.state_widths[b.index])
    return out
