"""The fused fast path: a single-rate plan as one Python function.

The interpreted run loop (:meth:`Simulator.advance`) pays, per block and tick,
for reading inputs out of the slot list, packing tuples and a call. For a
diagram whose blocks all hit at every tick, this module writes the whole tick
as straight-line Python instead: every signal component and every state
component is a local variable, blocks that define ``emit`` are inlined from
their own source templates, and the others are called through their kernels
with their components packed into tuples. The semantics are those of the
interpreted loop, tick for tick and bit for bit (``tests/engine/test_fused.py``).

The generated source is built only from the blocks' templates, from names this
module makes up and from finite float literals (see :mod:`blocks.engine.emit`);
``Simulator.fused_source`` shows it. On a non-finite value or an exception the
function stops before committing that tick's states, so the interpreted loop can
replay the tick and name the block, the port and the time exactly as it does
without the fast path.
"""

from __future__ import annotations

import linecache
import math
from collections.abc import Callable
from dataclasses import dataclass
from itertools import count

from blocks.engine.emit import EmitContext, Emitted
from blocks.engine.recorder import Recorder
from blocks.engine.schedule import ExecutionPlan

_serial = count()

#: Components summed per ``sum((...))`` call in the finite check (keeps the source flat).
_CHUNK = 200


@dataclass
class FusedPlan:
    """A compiled fused tick loop and its source.

    ``run(k0, k1, states, values, logs)`` advances from tick k0 to k1, updating
    the lists ``states`` and ``values`` in place, and returns the tick it stopped
    at: k1, or the first tick whose values were not finite (that tick's states
    are not committed, its recorder rows are).
    """

    source: str
    run: Callable[..., int]
    emitted_blocks: list[str]
    called_blocks: list[str]


class TickInterrupted(Exception):
    """Carries the tick at which a block's exception interrupted the fused loop."""

    def __init__(self, k: int, cause: BaseException) -> None:
        super().__init__(k)
        self.k = k
        self.cause = cause


def fusable(plan: ExecutionPlan) -> bool:
    """Whether the plan can run fused: a single run in which every block hits at every tick."""
    return plan.backend.members is None and plan.hyperperiod == 1 and not plan.startup


def build_fused(plan: ExecutionPlan) -> FusedPlan:
    """Write, compile and return the fused loop of ``plan`` (which must be :func:`fusable`)."""
    diagram = plan.diagram
    tick = plan.phases[0]
    names = list(diagram.blocks)
    namespace: dict = {"isfinite": math.isfinite, "TickInterrupted": TickInterrupted}
    slot_vars = {
        slot: [f"v{slot}_{i}" for i in range(port.width)]
        for name in names
        for slot, port in zip(
            plan.slots[name].outputs, diagram.blocks[name].output_ports, strict=True
        )
    }
    state_len = [len(diagram.blocks[n].initial_state()) for n in names]
    state_vars = [[f"x{b}_{i}" for i in range(m)] for b, m in enumerate(state_len)]
    new_vars = [[f"n{b}_{i}" for i in range(m)] for b, m in enumerate(state_len)]

    outputs_src: list[str] = []
    updates_src: list[str] = []
    emitted, called = [], []
    output_fns = {index: fn for index, fn, _get, _lo, _hi in tick.outputs}
    update_fns = {index: fn for index, fn, _get in tick.updates}
    for name in plan.order:
        s = plan.slots[name]
        block = diagram.blocks[name]
        if isinstance(block, Recorder):
            continue
        b = s.index
        ctx = EmitContext(
            prefix=f"b{b}",
            inputs={
                p.name: slot_vars[slot] for p, slot in zip(block.input_ports, s.inputs, strict=True)
            },
            outputs={
                p.name: slot_vars[slot]
                for p, slot in zip(block.output_ports, s.outputs, strict=True)
            },
            state=state_vars[b],
            new_state=new_vars[b],
            namespace=namespace,
        )
        code = block.emit(ctx) if hasattr(block, "emit") else None
        if code is None:
            code = _call_kernels(ctx, output_fns.get(b), update_fns.get(b))
            called.append(name)
        else:
            emitted.append(name)
        header = f"# {name} ({type(block).__name__})"
        if block.output_ports and code.output:
            outputs_src += [header, *code.output]
        if block.has_state and code.update:
            updates_src += [header, *code.update]

    records_src = []
    for index, _get in tick.records:
        rec_name = names[index]
        rec = plan.slots[rec_name]
        flat = ", ".join(v for slot in rec.inputs for v in slot_vars[slot])
        records_src.append(f"log{index}((k, {flat}))")

    stateful = [b for b in range(len(names)) if state_vars[b]]
    checked = [v for slot in sorted(slot_vars) for v in slot_vars[slot]]
    checked += [v for b in stateful for v in new_vars[b]]
    check = (
        " + ".join(
            f"sum(({', '.join(checked[i : i + _CHUNK])},))" for i in range(0, len(checked), _CHUNK)
        )
        or "0.0"
    )
    commit = [f"{_tuple(state_vars[b])} = {_tuple(new_vars[b])}" for b in stateful]

    lines = ["def fused_run(k0, k1, states, values, logs, dt):"]
    body = []
    for index, _get in tick.records:
        body.append(f"log{index} = logs[{index}].append")
    body += [f"{_tuple(state_vars[b])} = states[{b}]" for b in stateful]
    for slot, variables in sorted(slot_vars.items()):
        body.append(f"{_tuple(variables)} = values[{slot}]")
    body.append("k = k0")
    body.append("try:")
    loop = ["for k in range(k0, k1):", "    t = k * dt"]
    loop += ["    " + line for line in outputs_src + records_src + updates_src]
    loop += [f"    if not isfinite({check}):", "        break"]
    loop += ["    " + line for line in commit]
    loop += ["else:", "    k = k1"]
    body += ["    " + line for line in loop]
    body.append("except BaseException as exc:  # states stay those at the start of tick k")
    body.append("    stop = TickInterrupted(k, exc)")
    body.append("else:")
    body.append("    stop = None")
    body += [f"states[{b}] = {_tuple(state_vars[b])}" for b in stateful]
    for slot, variables in sorted(slot_vars.items()):
        body.append(f"values[{slot}] = {_tuple(variables)}")
    body.append("if stop is not None:")
    body.append("    raise stop")
    body.append("return k")
    lines += ["    " + line for line in body]
    source = "\n".join(lines) + "\n"

    filename = f"<blocks fused plan {next(_serial)}: {diagram.name}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    compiled = compile(source, filename, "exec")
    exec(compiled, namespace)  # the source generated above, see the module doc
    return FusedPlan(source, namespace["fused_run"], emitted, called)


def _call_kernels(ctx: EmitContext, output: Callable | None, update: Callable | None) -> Emitted:
    """Source that calls a block's kernels with its components packed into tuples."""
    state = _tuple(ctx.state) if ctx.state else "()"
    inputs = "(" + "".join(f"{_tuple(v)}, " for v in ctx.inputs.values()) + ")"
    code = Emitted()
    if output is not None and ctx.outputs:
        out_fn = ctx.bind(output, "output")
        targets = ", ".join(_tuple(v) for v in ctx.outputs.values())
        code.output.append(f"{targets}, = {out_fn}(t, {state}, {inputs})")
    if update is not None and ctx.new_state:
        upd_fn = ctx.bind(update, "update")
        code.update.append(f"{_tuple(ctx.new_state)} = {upd_fn}(t, {state}, {inputs})")
    return code


def _tuple(names: list[str]) -> str:
    return f"({', '.join(names)},)" if names else "()"
