"""The continuous part as numba source: right-hand side, surfaces, event handler and solver.

The generated module holds, beside the tick loop, four functions generated
from :mod:`.continuous_trace` with the solver's signatures
(``rhs(t, y, args, out)``, ``crossings(t, y, args, out)``,
``apply_events(t, y, args, crossed)``, ``time_sources(t, y, args)``, which
writes the held sources' outputs into V; ``args`` is ``(X, V, C, P, F)``: the
flat states after the tick, the held values, the shared and this member's
constants of the continuous part, the fault flag), followed by the solver's own source
(:func:`blocks.engine.continuous.interval.interval_source`), compiled with them.
A guard of a block (or a division by zero) makes the function write a NaN, so
the solver stops as at a non-finite value and the tick is run again interpreted,
which names the fault.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

from blocks.engine.continuous.interval import interval_source
from blocks.engine.trace.continuous_trace import ContinuousPrograms
from blocks.engine.trace.lines import ConstantTable, Dialect, tick_lines
from blocks.engine.trace.numba_module import DECORATOR


@dataclass
class ContinuousSource:
    """The functions' source and the constant table they read (``CC``, ``CP``).

    ``functions`` is the part's four functions and the solver's source;
    ``part_functions`` the four alone.
    """

    functions: str
    constants: ConstantTable
    part_functions: str = ""


def continuous_source(
    programs: ContinuousPrograms, dialect: Dialect, decorator: str = DECORATOR
) -> ContinuousSource:
    """The source of the continuous part's three functions and of the solver.

    ``decorator`` goes before every function: by default numba's ``njit`` as the
    compile cache's loader binds it (:mod:`.numba_module`, cached or not); "" for
    Python.
    """
    constants = ConstantTable.of(SimpleNamespace(programs=programs.programs))  # type: ignore[arg-type]
    y_of = {flat: j for j, flat in enumerate(programs.part.y_index)}
    functions = [
        ("rhs", "out", programs.rhs),
        ("crossings", "out", programs.crossings),
        ("apply_events", "crossed", programs.events),
        ("time_sources", "", programs.sources),
    ]
    parts = [
        _function(name, last, tick, i, constants, dialect, y_of, decorator)
        for i, (name, last, tick) in enumerate(functions)
    ]
    own = "\n\n".join(parts)
    return ContinuousSource(own + "\n\n" + interval_source(decorator), constants, own)


def _function(
    name: str,
    last: str,
    tick: Any,
    index: int,
    constants: ConstantTable,
    dialect: Dialect,
    y_of: dict[int, int],
    decorator: str,
) -> str:
    outputs = {"out": "out", "crossed": "state", "": "values"}[last]
    src = tick_lines(tick, index, constants, dialect, _no_opaque)
    nodes = tick.program.nodes
    lines = ["X, V, C, P, F = args"]
    lines += [f"c{i} = C[{i}]" for i in range(len(constants.shared))]
    lines += [f"p{i} = P[{i}]" for i in range(len(constants.member))]
    lines += constants.array_bindings("C[{0}:{1}]", "P[{0}:{1}]")
    states = sorted({n.attr for n in nodes if n.op == "state"})
    lines += [f"x{i} = y[{y_of[i]}]" if i in y_of else f"x{i} = X[{i}]" for i in states]
    lines += [f"v{j} = V[{j}]" for j in sorted({n.attr for n in nodes if n.op == "held"})]
    lines += [f"a{i} = crossed[{i}]" for i in sorted({n.attr for n in nodes if n.op == "arg"})]
    lines += src.body
    for target, value in src.commits:
        if outputs == "out":
            lines.append(f"out[{target}] = {value}")
        elif outputs == "values":
            lines.append(f"V[{target}] = {value}")
        else:
            lines.append(f"X[{target}] = {value}")
            if target in y_of:
                lines.append(f"y[{y_of[target]}] = {value}")
    nan_target = "out[0]" if outputs == "out" else "y[0]"
    for guard in src.guards:  # a fault of the block: flagged (the run stops), and no value
        lines += [f"if {guard}:", "    F[0] = 1.0", f"    {nan_target} = np.nan"]
    if not src.commits and outputs != "state":
        lines.append("pass")
    body = "\n".join("    " + line for line in lines)
    head = f"{decorator}\n" if decorator else ""
    params = f"t, y, args, {last}" if last else "t, y, args"
    return f"{head}def {name}({params}):\n{body}\n"


def _no_opaque(*args: Any) -> list[str]:
    raise ValueError("a compiled continuous part has no opaque blocks")
