"""The traced tick programs of a diagram as C: one function per program, and its tables.

The C is a third generator of the same programs the Python and numba engines
run (:mod:`blocks.engine.trace.lines` writes the body of each): every node is
one C99 double or int operation in the order the block wrote it, compiled
without reassociation or contraction (``-ffp-contract=off``), so the C computes
the same bits as the block's own Python on floats. Python's ``%`` and ``//``
on floats keep their Python meaning (:data:`PYTHON_FLOAT_HELPERS`).

``blocks_program_tick(p, t, X, V, C, S, commit)`` runs program ``p`` at time
``t`` (s) on the flat states X, held values V and constants C, with S as
scratch for its array values (:attr:`CProgram.scratch` doubles): it checks the
block guards and that every new value is finite, then writes the outputs into
V and, if ``commit``, the new states into X. It returns 0, or the 1-based index
of the entry of ``blocks_program_faults`` that says what stopped it (nothing is
written then). The constants are a table, not literals, so the values that
come from block parameters can be set at run time; a constant array (a table,
a matrix) follows the scalars in it, and an array node is a loop over static
bounds (:mod:`blocks.engine.trace.array_lines`), so the source does not grow
with the data.

Only what C can run is accepted: no opaque (Python) blocks, no per-member
constants, no continuous part (the solver exists as Python and numba source
only); :class:`CSourceError` says which and why.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

from blocks.engine import ops
from blocks.engine.trace.array_lines import ArrayRef, CLines
from blocks.engine.trace.diagram_trace import DiagramTrace
from blocks.engine.trace.lines import PYTHON_INFIX, ConstantTable, Dialect, Syntax, tick_lines
from blocks.errors import BlocksError

#: Python's float ``%`` and ``//`` (sign of the divisor, floor of the quotient), in C.
PYTHON_FLOAT_HELPERS = """\
static inline double py_mod(double a, double b) {
    double m = fmod(a, b);
    if (m != 0.0) {
        if ((b < 0.0) != (m < 0.0)) m += b;
    } else {
        m = copysign(0.0, b);
    }
    return m;
}

static inline double py_floordiv(double a, double b) {
    double m = fmod(a, b);
    double d = (a - m) / b;
    if (m != 0.0 && ((b < 0.0) != (m < 0.0))) d -= 1.0;
    if (d != 0.0) {
        double f = floor(d);
        if (d - f > 0.5) f += 1.0;
        return f;
    }
    return copysign(0.0, a / b);
}
"""

#: C's syntax for the IR (comparisons and logic give ints, used as C's truth values).
C_SYNTAX = Syntax(
    infix={op: text for op, text in PYTHON_INFIX.items() if op not in ("pow", "mod", "floordiv")}
    | {"and": "&&", "or": "||"},
    calls={"pow": "pow", "mod": "py_mod", "floordiv": "py_floordiv"},
    invert="!{0}",
    to_float="{0} ? 1.0 : 0.0",
    select="{0} ? {1} : {2}",
)
_LEAF = re.compile(r"([cxva])(\d+)")
_LEAF_ARRAYS = {"c": "C", "x": "X", "v": "V"}


class CSourceError(BlocksError):
    """The diagram's programs cannot be written as C (the reason names the block)."""


@dataclass
class CProgram:
    """The C source of a traced diagram and the facts its tables hold.

    ``constants`` are the values of ``C`` the source was traced with (in table
    order: the scalars, then the constant arrays' elements), ``faults`` the text of
    each fault code, ``startup``/``phases`` the program each start-up tick and each
    phase of the hyperperiod runs, ``scratch`` the doubles ``S`` must hold.
    """

    source: str
    constants: list[float]
    faults: list[str]
    startup: list[int]
    phases: list[int]
    state_count: int
    value_count: int
    scratch: int = 0
    fault_blocks: list[str] = field(default_factory=list)


def c_literal(value: float) -> str:
    """A double as C text that reads back as the same bits."""
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "(-INFINITY)"
    text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"


def c_string(text: str) -> str:
    """``text`` as a C string literal (ASCII, escaped; ``?`` too, so no trigraph forms)."""
    out = []
    for ch in text:
        if ch in '\\"?':
            out.append("\\" + ch)
        elif 32 <= ord(ch) < 127:
            out.append(ch)
        else:
            out.append("?")
    return '"' + "".join(out) + '"'


def c_program(
    trace: DiagramTrace, block_names: list[str] | None = None, entry: str = "blocks_program_tick"
) -> CProgram:
    """The C of every tick program of ``trace`` (see the module doc).

    ``entry`` names the dispatching function (``blocks_program_tick``): two programs
    linked into one binary need two names.
    """
    names = block_names or list(trace.plan.diagram.blocks)
    if trace.opaque:
        name, why = next(iter(trace.opaque.items()))
        raise CSourceError(f"block {name!r} does not trace ({why}); C needs traced math")
    if trace.continuous is not None or trace.continuous_untraced is not None:
        continuous = [n for n, b in trace.plan.diagram.blocks.items() if b.is_continuous]
        raise CSourceError(
            f"block {continuous[0] if continuous else '?'!r} is continuous; the solver is not "
            "generated as C (export a sampled version of it, dt > 0)"
        )
    constants = ConstantTable.of(trace)
    if constants.member:
        raise CSourceError("a members run has per-member parameters; C takes one value each")
    dialect = Dialect(
        call=lambda fn, args: f"{fn}({', '.join(args)})",
        record=lambda r, comps: [],
        divide_guards=True,
        track_block=False,
        syntax=C_SYNTAX,
        leaf=lambda leaf: _LEAF.sub(lambda m: f"{_LEAF_ARRAYS[m[1]]}[{m[2]}]", leaf),
        assign=lambda name, dtype, text: (
            f"const {'int' if dtype == 'b' else 'double'} {name} = {text};"
        ),
        arrays=CLines,
    )
    faults: list[str] = []
    blocks_of_faults: list[str] = []  # the block each fault names, in the order of faults
    functions: list[str] = []
    value_names = _value_names(trace)
    scratch = 0
    for p, tick in enumerate(trace.programs):
        source = tick_lines(tick, p, constants, dialect, _no_opaque)
        body = [f"static int program_{p}(double t, double *X, double *V, const double *C,"]
        body.append("                     double *S, int commit) {")
        body += ["    " + line for line in source.body]
        for guard, name in zip(tick.program.guards, source.guards, strict=True):
            faults.append(_guard_text(trace, names, guard))
            blocks_of_faults.append(names[guard.block])
            body.append(f"    if ({name}) return {len(faults)};")
        checked, checked_arrays = _checked_texts(names, tick, value_names)
        for name, (what, block) in zip(source.checked, checked, strict=True):
            faults.append(what)
            blocks_of_faults.append(block)
            body.append(f"    if (!isfinite({name})) return {len(faults)};")
        for ref, (what, block) in zip(source.checked_arrays, checked_arrays, strict=True):
            faults.append(what)
            blocks_of_faults.append(block)
            body.append(f"    for (long e = 0; e < {ref.size}; ++e) {{")
            body.append(f"        if (!isfinite({ref.element('e')})) return {len(faults)};")
            body.append("    }")
        finals = [(f"V[{j}]", name) for j, name in source.write_pairs]
        commits = [(f"X[{i}]", name) for i, name in source.commits]
        # Every new value is read before any is written (a new value may be an old one).
        for k, (_, name) in enumerate(finals + commits):
            body.append(f"    const double w{k} = {name};")
        array_commits, extra = _array_commits(source.array_commits, source.scratch)
        body += ["    " + line for line in extra]
        scratch = max(scratch, source.scratch + sum(r.size for _, r in source.array_commits))
        for k, (target, _) in enumerate(finals):
            body.append(f"    {target} = w{k};")
        if commits or array_commits:
            body.append("    if (commit) {")
            body += [f"        {t} = w{len(finals) + k};" for k, (t, _) in enumerate(commits)]
            body += ["        " + line for line in array_commits]
            body.append("    }")
        body += [
            "    (void)t; (void)X; (void)V; (void)C; (void)S; (void)commit;",
            "    return 0;",
            "}",
        ]
        functions.append("\n".join(body))
    dispatch = [f"int {entry}(int p, double t, double *X, double *V, const double *C,"]
    dispatch += ["                        double *S, int commit) {", "    switch (p) {"]
    for p in range(len(trace.programs)):
        dispatch.append(f"    case {p}: return program_{p}(t, X, V, C, S, commit);")
    dispatch += ["    default: return -1;", "    }", "}"]
    header = [
        "/* GENERATED by blocks from the traced programs of a diagram; do not edit.",
        f"   Diagram {_comment(trace.plan.diagram.name)}: {len(trace.programs)} program(s), "
        f"{trace.state_count} states, {trace.value_count} values, "
        f"{len(constants.shared)} constants"
        + (f", {len(constants.arrays)} constant arrays" if constants.arrays else "")
        + ". */",
        "#include <math.h>",
        "",
        f"int {entry}(int p, double t, double *X, double *V, const double *C, "
        "double *S, int commit);",
        "",
        *helpers_used(functions),
    ]
    text = "\n".join(header) + "\n" + "\n\n".join(functions) + "\n\n" + "\n".join(dispatch)
    return CProgram(
        source=text + "\n",
        constants=constants.packed_shared().tolist(),
        faults=faults,
        startup=list(trace.startup_programs),
        phases=list(trace.phase_programs),
        state_count=trace.state_count,
        value_count=trace.value_count,
        scratch=scratch,
        fault_blocks=blocks_of_faults,
    )


def _array_commits(commits: list[tuple[int, ArrayRef]], free: int) -> tuple[list[str], list[str]]:
    """The copies that commit new array states, and the lines that must run before any write.

    A new state that reads the old states (a view of X other than itself) is copied into
    scratch (from ``free`` on) first, so that every new value is read before any is written.
    """
    lines, before = [], []
    for target, ref in commits:
        if ref.base == "X" and ref.offset == target and ref.stride == 1:
            continue  # the state unchanged
        source = ref
        if ref.base == "X":
            before += [
                f"for (long e = 0; e < {ref.size}; ++e) S[{free} + e] = {ref.element('e')};",
            ]
            source = ArrayRef("S", free, 1, ref.size, "f", -1)
            free += ref.size
        lines.append(
            f"for (long e = 0; e < {ref.size}; ++e) X[{target} + e] = {source.element('e')};"
        )
    return lines, before


def helpers_used(functions: list[str]) -> list[str]:
    """The functions of :data:`PYTHON_FLOAT_HELPERS` that ``functions`` call (a compiler
    warns of an unused static one)."""
    helpers = PYTHON_FLOAT_HELPERS.strip().split("\n\n")
    body = "\n".join(functions)
    return [h + "\n" for h in helpers if h.split("(")[0].split()[-1] + "(" in body]


def _no_opaque(*args: Any) -> list[str]:
    raise CSourceError("a C program has no opaque blocks")


def _comment(text: str) -> str:
    return "".join(c if 32 <= ord(c) < 127 and c not in "*/" else "_" for c in text)


def _guard_text(trace: DiagramTrace, names: list[str], guard: Any) -> str:
    block = trace.plan.diagram.blocks[names[guard.block]]
    where = f"block {names[guard.block]!r} in {guard.stage}()"
    if guard.kind == "divide":
        return f"{where}: a division by zero"
    what = getattr(block, "fault_description", "") or "its fault condition holds"
    return f"{where}: {what}"


def _value_names(trace: DiagramTrace) -> dict[int, str]:
    """``block.port[i]`` (1-based, as the FMU names it) of every flat held value."""
    found: dict[int, str] = {}
    offsets = trace.value_offset
    for slot, signal in enumerate(trace.plan.slot_names):
        for i in range(trace.value_widths[slot]):
            found[offsets[slot] + i] = f"{signal}[{i + 1}]"
    return found


def _checked_texts(
    names: list[str], tick: Any, value_names: dict[int, str]
) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """What each checked value of ``tick`` is and the block it names, in its order:
    outputs, then new states; the scalars' and the arrays' (a state kept as one array)
    apart."""
    texts = [
        (f"output {value_names[j]} is not finite", _block_of(value_names[j]))
        for j, _ in tick.writes
    ]
    arrays = []
    nodes_of = tick.program.nodes
    for b, nodes in tick.new_states:
        for i, n in enumerate(nodes):
            if nodes_of[n].shape:
                what = f"block {names[b]!r}: a new state component is not finite"
                arrays.append((what, names[b]))
            else:
                what = f"block {names[b]!r}: new state component {i + 1} is not finite"
                texts.append((what, names[b]))
    return texts, arrays


def _block_of(value_name: str) -> str:
    """The block of ``block.port[i]`` (a subsystem's block name has dots of its own)."""
    return value_name.rsplit("[", 1)[0].rsplit(".", 1)[0]


#: The libm functions the generated C calls, and their single-precision names.
_LIBM = sorted({*ops.UNARY, *ops.BINARY, "pow", "fmod", "copysign"}, key=len, reverse=True)
_LIBM_CALL = re.compile(r"\b(" + "|".join(_LIBM) + r")\(")
_DOUBLE_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d+)(?![\w.])")


def single_precision(source: str) -> str:
    """The C of :func:`c_program` in single precision: ``float`` values, the ``f`` libm
    functions (``sinf``) and float literals, for targets whose FPU has no double.

    The source is generated text (no text of a diagram but its escaped name in the
    first comment); a double left over would be promoted, which a compile with
    ``-Wdouble-promotion -Werror`` refuses.
    """
    text = re.sub(r"\bdouble\b", "float", source)
    text = _LIBM_CALL.sub(lambda m: f"{m[1]}f(", text)
    return _DOUBLE_LITERAL.sub(lambda m: f"{m[1]}f", text)
