"""Transfers between named signals of the linearized sampled loop, and loop transfers.

Two questions about a diagram around a point of its run, answered by the
Jacobian of the window map (see :mod:`blocks.analysis.linearize`) extended by
an input and an output:

:func:`signal_transfer`
    from an additive disturbance on one signal to another signal: the signal
    ``from_signal`` is computed by its block, then u is added to it before
    anything reads it; ``to_signal`` is read at the first tick of the window.
:func:`loop_transfer`
    the loop broken at a signal (an *analysis point*): what the block computes
    is measured (y), and what the rest of the diagram reads is replaced by u.
    The open loop G maps u to y; the loop transfer is L = −G, the
    negative-feedback convention of ``control.stability_margins`` and
    ``control.nyquist_plot``: closing u = y gives back the closed loop, whose
    poles are the zeros of det(I + L).

Both return a discrete python-control StateSpace with dt = window length. The
input enters at every hit of its block within the window (held in between, as
the block's own output would be), so the window must start at a hit of that
block. A signal is ``block.port`` (the whole port) or ``block.port[i]`` (one
component).

The window is run by a copy of the simulator's tick loop that can touch a
value slot after its block computed it; the tests check that without a touch
it reproduces :meth:`Simulator.advance` exactly. In a hybrid diagram the
solver integrates the continuous states between ticks as in a run, and the
signal must be one that holds between ticks (the output of a discrete block):
a signal the solver recomputes at its minor steps would be touched at the
ticks alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np

from blocks.analysis.linearize import RELATIVE_STEP, run_state_at
from blocks.analysis.state_vector import StateLayout, layout_for
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.scoped_names import split_signal
from blocks.engine.simulator import RunState, Simulator
from blocks.engine.subsystem import signal_end
from blocks.errors import DiagramError


@dataclass(frozen=True)
class Signal:
    """A named signal: the output port ``block.port``, or one component of it.

    ``block`` and ``port`` are as the signal was named (``controller.Fa``, the output of a
    subsystem instance, names its transfers); ``flat`` is the output port of the flat
    diagram that it is (``controller.adaptive.Fa``), whose block is touched.
    """

    block: str
    port: str
    slot: int
    components: tuple[int, ...]
    flat: Endpoint

    @property
    def label(self) -> str:
        """``block_port``, for the name of a system (python-control refuses dots, so those of a
        scoped block, ``controller.impedance``, become underscores too)."""
        return f"{self.block.replace('.', '_')}_{self.port}"

    @property
    def names(self) -> list[str]:
        """One name per component, ``block_port[i]`` (dots as in :attr:`label`)."""
        return [f"{self.label}[{i}]" for i in self.components]


def resolve_signal(sim: Simulator, text: str) -> Signal:
    """The :class:`Signal` that ``text`` (``block.port`` or ``block.port[i]``) names."""
    found = split_signal(text)
    if found is None:
        raise DiagramError(f"{text!r} is not a signal: write block.port or block.port[i]")
    named, port_name, index = found
    end = signal_end(sim.diagram, Endpoint(named, port_name))  # controller.Fa: its inner port
    hierarchy = sim.diagram.hierarchy
    instance = hierarchy.find(named) if hierarchy is not None and end.block == named else None
    if instance is not None and instance.subsystem is not None and named not in sim.diagram.blocks:
        outputs = ", ".join(instance.outputs) or "none"
        raise DiagramError(
            f"{text!r}: subsystem {named!r} has no output {port_name!r}; its outputs are "
            f"{outputs} (a signal inside it is {named}.BLOCK.PORT)",
            block=named,
            port=port_name,
        )
    block_name = end.block
    block = sim.diagram.block(block_name)
    port = block.output_port(end.port)
    slot = sim.plan.slot_of(str(end))
    if index is None:
        comps = tuple(range(port.width))
    else:
        if index >= port.width:
            raise DiagramError(
                f"{text!r}: port {block_name}.{port_name} has width {port.width}",
                block=block_name,
                port=port_name,
            )
        comps = (index,)
    return Signal(named, port_name, slot, comps, end)


def run_window(
    sim: Simulator,
    state: RunState,
    k_end: int,
    touch: Callable[[int, int, list], None] | None = None,
) -> None:
    """Advance ``state`` in place to ``k_end`` like :meth:`Simulator.advance`.

    ``touch(k, block_index, values)`` is called right after a block computed
    its outputs at tick ``k``; it may read and change the value list.
    """
    plan = sim.plan
    values, states = state.values, state.states
    dt = plan.base_step
    for k in range(state.k, k_end):
        tick = plan.plan_at(k)
        t = k * dt
        for index, output, get, lo, hi in tick.outputs:
            values[lo:hi] = output(t, states[index], get(values))
            if touch is not None:
                touch(k, index, values)
        for index, update, get in tick.updates:
            states[index] = update(t, states[index], get(values))
        sim.integrate_interval(k, states, values)  # continuous states, if any
    state.k = k_end


def signal_transfer(
    diagram: Diagram | Simulator,
    from_signal: str,
    to_signal: str,
    *,
    at: float | None = None,
    state: RunState | None = None,
) -> control.StateSpace:
    """The linearized transfer from an additive disturbance on ``from_signal`` to ``to_signal``."""
    sim, start = run_state_at(diagram, at=at, state=state)
    source = resolve_signal(sim, from_signal)
    target = resolve_signal(sim, to_signal)
    return _io_system(sim, start, source, target, replace=False)


def loop_transfer(
    diagram: Diagram | Simulator,
    signal: str,
    *,
    at: float | None = None,
    state: RunState | None = None,
) -> control.StateSpace:
    """The loop transfer L = −G of the loop broken at ``signal`` (see the module docstring)."""
    sim, start = run_state_at(diagram, at=at, state=state)
    point = resolve_signal(sim, signal)
    open_loop = _io_system(sim, start, point, point, replace=True)
    loop = control.ss(
        open_loop.A,
        open_loop.B,
        -np.asarray(open_loop.C),
        -np.asarray(open_loop.D),
        open_loop.dt,
        states=open_loop.state_labels,
        inputs=open_loop.input_labels,
        outputs=[f"{n}_return" for n in point.names],
        name=f"L_{point.label}",
    )
    return loop


def _io_system(
    sim: Simulator, start: RunState, source: Signal, target: Signal, *, replace: bool
) -> control.StateSpace:
    window = sim.plan.hyperperiod
    k0 = start.k
    block = source.flat.block
    block_index = sim.plan.slots[block].index
    if block_index not in {row[0] for row in sim.plan.plan_at(k0).outputs}:
        raise DiagramError(
            f"block {block!r} does not hit at t = {k0 * sim.base_step:g} s; "
            "choose a time at one of its samples",
            block=block,
        )
    if sim.continuous is not None and block in {s.name for s in sim.continuous.minor}:
        raise DiagramError(
            f"{source.block}.{source.port} is recomputed between ticks by the solver: in a "
            "hybrid diagram take a signal held between ticks (the output of a discrete "
            "block); a continuous diagram's loop is continuous_io.continuous_loop_transfer",
            block=block,
        )
    layout: StateLayout = layout_for(sim, k0)
    x0 = layout.flatten(start)
    n, m = x0.size, len(source.components)

    def window_map(
        x: np.ndarray, u: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        run = layout.unflatten(x, start)
        seen: dict[str, np.ndarray] = {}

        def touch(k: int, index: int, values: list) -> None:
            if index == block_index:
                comps = list(values[source.slot])
                if k == k0:
                    seen["computed"] = np.array([comps[i] for i in source.components])
                if u is not None:
                    for j, i in enumerate(source.components):
                        comps[i] = u[j] if replace else comps[i] + u[j]
                    values[source.slot] = tuple(comps)

        def measure(k: int, index: int, values: list) -> None:
            touch(k, index, values)
            if k == k0:
                seen["target"] = np.array([values[target.slot][i] for i in target.components])

        if sim.continuous is not None:
            sim.reset_solver()  # the step size must not carry over from the last evaluation
        run_window(sim, run, k0 + window, measure)
        y = seen["computed"] if replace and target == source else seen["target"]
        return layout.flatten(run), y, seen["computed"]

    _, y_nominal, computed = window_map(x0, None)
    u0 = computed.copy() if replace else np.zeros(m)
    # Zero-state columns first, then the input columns: central differences in both.
    A = np.zeros((n, n))
    C = np.zeros((y_nominal.size, n))
    B = np.zeros((n, m))
    D = np.zeros((y_nominal.size, m))
    for i in range(n + m):
        h = RELATIVE_STEP * max(1.0, abs(x0[i] if i < n else u0[i - n]))
        xp, xm, up, um = x0.copy(), x0.copy(), u0.copy(), u0.copy()
        if i < n:
            xp[i] += h
            xm[i] -= h
            width = xp[i] - xm[i]
        else:
            up[i - n] += h
            um[i - n] -= h
            width = up[i - n] - um[i - n]
        fp, yp, _ = window_map(xp, up)
        fm, ym, _ = window_map(xm, um)
        if i < n:
            A[:, i] = (fp - fm) / width
            C[:, i] = (yp - ym) / width
        else:
            B[:, i - n] = (fp - fm) / width
            D[:, i - n] = (yp - ym) / width
    return control.ss(
        A,
        B,
        C,
        D,
        window * sim.base_step,
        states=layout.names,
        inputs=[f"{name}_in" for name in source.names],
        outputs=target.names if not (replace and target == source) else source.names,
        name=f"{source.label}_to_{target.label}",
    )


def closed_loop_matrix(open_loop: control.StateSpace) -> np.ndarray:
    """A of the loop closed by u = y around an open loop G (from :func:`loop_transfer`: −L)."""
    A, B, C, D = (
        np.asarray(x, dtype=float) for x in (open_loop.A, open_loop.B, open_loop.C, open_loop.D)
    )
    return A + B @ np.linalg.solve(np.eye(D.shape[0]) - D, C)
