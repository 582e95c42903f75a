"""The traced tick programs as one Python function: the ``python`` engine of a single run.

Every signal and state component is a local variable and every node one line
of arithmetic, so a tick costs what a hand-written loop of floats costs. Blocks
that could not be traced are called as they are (their ``output``/``update``
bound into the function's namespace). The function follows the fault protocol
of :mod:`blocks.engine.trace.lines`; an exception is re-raised as
:class:`TickInterrupted` with the tick and the block that was computing.
"""

from __future__ import annotations

import linecache
import math
from collections.abc import Callable
from dataclasses import dataclass
from itertools import count
from typing import Any

from blocks.engine.ops import ceil_float, floor_float
from blocks.engine.trace.array_lines import PythonLines, python_array_namespace
from blocks.engine.trace.diagram_trace import DiagramTrace
from blocks.engine.trace.ir import Node
from blocks.engine.trace.lines import (
    ConstantTable,
    Dialect,
    TickSource,
    array_state_ranges,
    simultaneous_commit,
    tick_lines,
)

_serial = count()

#: Components summed per ``sum((...))`` call in the finite check (keeps each line short).
_CHUNK = 100


class TickInterrupted(Exception):
    """An exception raised inside a generated tick loop, with the tick and the block.

    ``at`` is ``2 * block index + (1 if in update else 0)``, or -1 before any block ran.
    """

    def __init__(self, k: int, at: int, cause: BaseException) -> None:
        super().__init__(k)
        self.k = k
        self.at = at
        self.cause = cause


@dataclass
class GeneratedLoop:
    """A generated tick loop, its source and the constants it is called with.

    ``run(k0, k1, dt, X, V, logs, N)`` advances the flat state list X and held
    value list V in place from tick k0 to k1 and returns ``(k, fault)``: ``fault``
    is 0 when it reached k1, else the tick k stopped at had a fault: ``-1`` a
    non-finite value (or a finite check whose sum overflowed), ``g > 0`` guard
    ``guards[g - 1]`` (program index, guard). On a fault, V holds tick k's outputs,
    X the states at its start, and N the new states as (flat index, value) pairs.
    """

    source: str
    run: Callable[..., tuple[int, int]]
    guards: list[tuple[int, Any]]


_PYTHON_FUNCTIONS = {
    "floor": "_floor",
    "ceil": "_ceil",
}


def _python_call(name: str, args: list[str]) -> str:
    return f"{_PYTHON_FUNCTIONS.get(name, name)}({', '.join(args)})"


def python_namespace() -> dict[str, Any]:
    """The names generated Python code calls: the ops functions as :mod:`math` has them."""
    namespace: dict[str, Any] = {
        "isfinite": math.isfinite,
        "TickInterrupted": TickInterrupted,
        "_floor": floor_float,
        "_ceil": ceil_float,
        **python_array_namespace(),
    }
    for name in ("sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh"):
        namespace[name] = getattr(math, name)
    for name in ("exp", "log", "log10", "sqrt", "fabs", "atan2", "hypot"):
        namespace[name] = getattr(math, name)
    return namespace


def build_python_loop(trace: DiagramTrace) -> GeneratedLoop:
    """Write and compile the Python tick loop of a single-run ``trace``."""
    constants = ConstantTable.of(trace)
    if constants.member:
        raise ValueError("the python engine runs single runs; members run interpreted")
    blocks = list(trace.plan.diagram.blocks.values())
    namespace = python_namespace()

    def opaque_call(i: int, node: Node, args: list[str], names: dict[int, str]) -> list[str]:
        b, stage, _serial_no = node.attr
        block = blocks[b]
        fn = f"blk{b}_{stage}"
        namespace[fn] = getattr(block, stage)
        n_state = len(block.initial_state())
        state, flat = args[:n_state], args[n_state:]
        ports, lo = [], 0
        for port in block.input_ports:
            ports.append(_tuple(flat[lo : lo + port.width]))
            lo += port.width
        call = f"{fn}(t, {_tuple(state)}, ({''.join(p + ', ' for p in ports)}))"
        prefix = names[i][: names[i].index("_") + 1]
        parts = [f"{prefix}{j}" for j in range(i + 1, i + 1 + _width(block, stage))]
        if stage == "update":
            return [f"{_tuple(parts)} = {call}"]
        targets, lo = [], 0
        for port in block.output_ports:
            targets.append(_tuple(parts[lo : lo + port.width]))
            lo += port.width
        return [f"{', '.join(targets)}, = {call}"]

    dialect = Dialect(
        call=_python_call,
        record=lambda r, comps: [f"log{r}((k, {', '.join(comps)}))"],
        divide_guards=False,
        track_block=True,
        arrays=PythonLines,
    )
    sources = [
        tick_lines(tick, p, constants, dialect, opaque_call)
        for p, tick in enumerate(trace.programs)
    ]
    guards = [(p, g) for p, tick in enumerate(trace.programs) for g in tick.program.guards]
    guards = [(p, g) for p, g in guards if g.kind != "divide"]
    source = _function(trace, constants, sources, guards)
    filename = f"<blocks python engine {next(_serial)}: {trace.plan.diagram.name}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    exec(compile(source, filename, "exec"), namespace)  # generated above; see module doc
    run = namespace["tick_loop"]
    shared = tuple(constants.shared) + tuple(constants.arrays)
    startup, phases = tuple(trace.startup_programs), tuple(trace.phase_programs)

    def runner(
        k0: int, k1: int, dt: float, X: list, V: list, logs: list, N: list
    ) -> tuple[int, int]:
        return run(k0, k1, dt, X, V, logs, shared, N, startup, phases)

    return GeneratedLoop(source, runner, guards)


def _width(block: Any, stage: str) -> int:
    if stage == "update":
        return len(block.initial_state())
    return sum(p.width for p in block.output_ports)


def _function(
    trace: DiagramTrace,
    constants: ConstantTable,
    sources: list[TickSource],
    guards: list[tuple[int, Any]],
) -> str:
    n_x, n_v = trace.state_count, trace.value_count
    ranges = array_state_ranges(trace)
    vs = [f"v{j}" for j in range(n_v)]
    cs = [f"c{i}" for i in range(len(constants.shared))]
    cs += [f"ca{j}" for j in range(len(constants.arrays))]
    recorders = sorted({r for tick in trace.programs for r, _ in tick.records})
    head = ["def tick_loop(k0, k1, dt, X, V, logs, C, N, T0, T1):"]
    pre = [f"log{r} = logs[{r}].append" for r in recorders]
    pre += _unpack(cs, "C") + _unpack_states(n_x, ranges) + _unpack(vs, "V")
    pre += ["k = k0", "at = -1", "fault = 0"]
    gid = {(p, id(g)): n + 1 for n, (p, g) in enumerate(guards)}
    loop = ["for k in range(k0, k1):", "    t = k * dt"]
    single = len(trace.programs) == 1
    if not single:
        n_startup, n_phases = len(trace.startup_programs), len(trace.phase_programs)
        loop.append(f"    p = T0[k] if k < {n_startup} else T1[k % {n_phases}]")
    for p, src in enumerate(sources):
        ind = "    " if single else "        "
        if not single:
            loop.append(f"    {'if' if p == 0 else 'elif'} p == {p}:")
        tick_guards = [
            (gid[(p, id(g))], name)
            for g, name in zip(
                [g for g in trace.programs[p].program.guards if g.kind != "divide"],
                src.guards,
                strict=True,
            )
        ]
        block = list(src.body)
        for g, name in reversed(tick_guards):
            block.append(f"if {name}:")
            block.append(f"    fault = {g}")
        check = _finite_check(src.checked + [f"_np.sum({r.numpy()})" for r in src.checked_arrays])
        condition = ("fault or " if tick_guards else "") + f"not isfinite({check})"
        block.append(f"if {condition}:")
        block += ["    " + w for w in src.writes]
        pending = [f"({i}, {name})" for i, name in src.commits]
        pending += [f"*enumerate({r.numpy()}.tolist(), {i})" for i, r in src.array_commits]
        block.append(f"    N[:] = [{', '.join(pending)}]")
        block.append("    fault = fault or -1")
        block.append("    break")
        block += src.writes + simultaneous_commit(src.commits, src.array_commits)
        loop += [ind + line for line in block]
    loop += ["else:", "    k = k1"]
    back = [f"X[:] = {_flat_states(n_x, ranges)}", f"V[:] = {_tuple(vs)}"]
    body = [*pre, "try:"]
    body += ["    " + line for line in loop]
    body += ["except BaseException as exc:"]
    body += ["    " + line for line in back]
    body += ["    raise TickInterrupted(k, at, exc) from exc"]
    body += back
    body.append("return k, fault")
    return "\n".join(head + ["    " + line for line in body]) + "\n"


def _finite_check(names: list[str]) -> str:
    if not names:
        return "0.0"
    return " + ".join(
        f"sum(({', '.join(names[i : i + _CHUNK])},))" for i in range(0, len(names), _CHUNK)
    )


def _unpack_states(n_x: int, ranges: list[tuple[int, int]]) -> list[str]:
    """The flat states as locals: scalars ``x<i>``, and each array state as a numpy array."""
    if not ranges:
        return _unpack([f"x{i}" for i in range(n_x)], "X")
    lines, at = [], 0
    for lo, n in [*ranges, (n_x, 0)]:
        if lo > at:
            lines += _unpack([f"x{i}" for i in range(at, lo)], f"X[{at}:{lo}]")
        if n:
            lines.append(f"xa{lo} = _np.array(X[{lo}:{lo + n}], dtype=_np.float64)")
        at = lo + n
    return lines


def _flat_states(n_x: int, ranges: list[tuple[int, int]]) -> str:
    """The locals back as the flat state list, in flat order."""
    if not ranges:
        return _tuple([f"x{i}" for i in range(n_x)])
    parts, at = [], 0
    for lo, n in [*ranges, (n_x, 0)]:
        parts += [f"x{i}" for i in range(at, lo)]
        if n:
            parts.append(f"*xa{lo}.tolist()")
        at = lo + n
    return f"[{', '.join(parts)}]"


def _unpack(names: list[str], source: str) -> list[str]:
    if not names:
        return []
    return [f"{_tuple(names)} = {source}"]


def _tuple(names: list[str]) -> str:
    return f"({', '.join(names)},)" if names else "()"
