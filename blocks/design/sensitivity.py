"""Sensitivities of a run: every recorded signal and its derivatives with respect to parameters.

``sensitivities(simulator, ["arm.ke", "controller.Gamma"], 10.0)`` runs the
diagram once and gives, beside its results, ∂y/∂p_j of every recorded signal y at
every row, from the run's traced tick programs in forward mode: the tangent
program (:mod:`blocks.engine.trace.tangent`) carries the derivatives of the states
and held values from tick to tick, so they are the exact derivatives of the
discrete run (of the computed sequence itself, rounding aside), not a finite
difference of two runs. How the parameters reach the program's constants, and
the derivatives of those, is found from the blocks' construction
(:mod:`blocks.design.probes`).

The tangent program runs compiled (numba) or as generated Python, as the
engine's own programs do; ``engine="auto"`` compiles when the cost model of
:mod:`blocks.engine.engines` says compiling pays. A run whose values or
derivatives stop being finite stops there (:class:`SensitivityError`, or the
run's own error when a value is at fault), keeping the rows before.

Continuous blocks (the solver's steps and events) are not differentiated yet: a
diagram with them is refused.
"""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from blocks.design.errors import DesignError, SensitivityError
from blocks.design.parameters import Parameter, block_parameter, values_of
from blocks.design.probes import Probed, follow, probe
from blocks.engine.diagram import Diagram
from blocks.engine.record_log import RecordLog
from blocks.engine.results import Results, build_results
from blocks.engine.schedule import ExecutionPlan
from blocks.engine.subsystem import flatten
from blocks.engine.trace.diagram_trace import DiagramTrace
from blocks.engine.trace.jacobian import JacobianError
from blocks.engine.trace.structure import same_structure
from blocks.engine.trace.tangent import TangentProgram, tangent_trace
from blocks.errors import SimulationError

ENGINES = ("auto", "compiled", "python")


@dataclass
class SensitivityResults:
    """A run's results and the derivatives of its recorded signals.

    ``results`` are the run's results as a plain run gives them (same rows, same
    values); ``derivatives[signal]`` has shape (rows, width, parameters):
    ∂signal/∂p_j in ``[..., j]``; ``values`` are the parameters' values.
    """

    results: Results
    parameters: tuple[str, ...]
    values: np.ndarray
    derivatives: dict[str, np.ndarray]
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        """The rows' times (s), as ``results.t``."""
        return self.results.t

    def __getitem__(self, signal: str) -> np.ndarray:
        return self.results[signal]

    def derivative(self, signal: str, parameter: str | int | None = None) -> np.ndarray:
        """∂signal/∂parameter, shape (rows, width); all parameters (rows, width, p) if None."""
        if signal not in self.derivatives:
            known = ", ".join(self.derivatives)
            raise KeyError(f"no recorded signal {signal!r}; recorded are {known}")
        d = self.derivatives[signal]
        if parameter is None:
            return d
        return d[..., self.index(parameter)]

    def index(self, parameter: str | int) -> int:
        """The position of a parameter (by name, or already a position)."""
        if isinstance(parameter, int):
            return parameter
        if parameter not in self.parameters:
            raise KeyError(
                f"no parameter {parameter!r}; the parameters are {', '.join(self.parameters)}"
            )
        return self.parameters.index(parameter)


class Sensitivities:
    """The sensitivities of a diagram's runs to some of its parameters, at any values of them.

    ``parameters`` are ``block.param`` names (or :class:`Parameter`, e.g. a diagram
    file's parameter that several blocks take); ``run(duration, values)`` runs at
    ``values`` (default: the diagram's). The tangent program of one structure is
    generated and compiled once and serves every point. ``record`` (``block.port``
    names) records those signals instead of the diagram's: a study that needs a few
    signals does not compute the derivatives of the others. ``expected_runs`` is how many runs
    a study expects (an optimizer's): ``engine="auto"`` compiles when that pays over them all.
    """

    def __init__(
        self,
        diagram: Diagram,
        parameters: Sequence[str | Parameter],
        *,
        base_step: float | None = None,
        engine: str = "auto",
        record: Sequence[str] | None = None,
        expected_runs: int = 1,
    ) -> None:
        if engine not in ENGINES:
            raise DesignError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
        self.diagram = flatten(diagram)
        if record is not None:
            self.diagram = recording(self.diagram, record)
        self.parameters = [
            p if isinstance(p, Parameter) else block_parameter(self.diagram, p) for p in parameters
        ]
        if not self.parameters:
            raise DesignError("name at least one parameter to differentiate with respect to")
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise DesignError(f"a parameter is named twice: {', '.join(names)}")
        self.base_step = base_step
        self.engine = engine
        #: How many runs the study expects: ``auto`` weighs compiling against them all.
        self.expected_runs = max(1, int(expected_runs))
        self.nominal = values_of(self.diagram, self.parameters)
        from blocks.engine.simulator import Simulator

        #: A plain simulator of the diagram: its base step and tick count are the runs'.
        self._simulator = Simulator(self.diagram, base_step=base_step, engine="python")
        self._kept: list[_Prepared] = []
        self._model: Probed | None = None
        if any(b.is_continuous for b in self.diagram.blocks.values()):
            continuous = [n for n, b in self.diagram.blocks.items() if b.is_continuous]
            raise DesignError(
                f"sensitivities through continuous blocks are not computed yet (block "
                f"{continuous[0]!r} is continuous); a discrete diagram is differentiated exactly",
                block=continuous[0],
            )

    @property
    def names(self) -> tuple[str, ...]:
        """The parameters' names, in order."""
        return tuple(p.name for p in self.parameters)

    def run(self, duration: float, values: Sequence[float] | None = None) -> SensitivityResults:
        """Run for ``duration`` s at ``values`` (default: the diagram's) with the derivatives."""
        values = self.nominal if values is None else np.asarray(values, dtype=float)
        if values.shape != (len(self.parameters),):
            raise DesignError(
                f"{len(self.parameters)} values are needed ({', '.join(self.names)}), got "
                f"{values.size}"
            )
        started = _time.perf_counter()
        probed = self._probe(values)
        plan = probed.trace.plan
        n_ticks = self._simulator.ticks_for(duration)
        prepared = self._prepared(probed, n_ticks)
        ready = _time.perf_counter()
        rows, stopped = _RUNNERS[prepared.engine](self, prepared, probed, n_ticks)
        meta = {
            "engine": prepared.engine,
            "sensitivity_parameters": list(self.names),
            "sensitivity_values": values.tolist(),
            "engine_prepare_s": ready - started,
        }
        status = "completed" if stopped is None else "failed"
        p = len(self.parameters)
        out = _assemble(plan, rows, p, duration, status, meta, self.names, values)
        if stopped is not None:
            self._explain(values, duration, stopped, out)
        return out

    def _probe(self, values: np.ndarray) -> Probed:
        """The trace at ``values`` and its derivatives: carried from the last probes when they
        are affine and still hold (:func:`~blocks.design.probes.follow`), else probed."""
        if self._model is not None:
            followed = follow(self._model, self.diagram, self.parameters, values, self.base_step)
            if followed is not None:
                return followed
        probed = probe(self.diagram, self.parameters, values, self.base_step)
        self._model = probed if probed.affine else None
        return probed

    def _prepared(self, probed: Probed, n_ticks: int) -> _Prepared:
        """The tangent program of the probed trace: one made for a trace of the same structure
        (its constants' values replaced), or a new one."""
        pattern = _pattern(probed)
        for kept in self._kept:
            if kept.pattern == pattern and same_structure(kept.trace, probed.trace):
                return kept.at(probed)
        try:
            extended, programs = tangent_trace(probed.trace, len(self.parameters), probed.constants)
        except JacobianError as exc:
            raise DesignError(f"the run cannot be differentiated: {exc}") from None
        made = _Prepared(probed.trace, pattern, extended, programs, self._engine(extended, n_ticks))
        self._kept = [made, *self._kept[: _KEPT - 1]]
        return made

    def _engine(self, extended: DiagramTrace, n_ticks: int) -> str:
        from blocks.engine.trace.numba_source import numba_available

        if self.engine == "python":
            return "python"
        missing = numba_available()
        if self.engine == "compiled":
            if missing:
                raise DesignError(f"the compiled engine needs numba: {missing}")
            return "compiled"
        if missing:
            return "python"
        return "compiled" if _compiling_pays(extended, n_ticks * self.expected_runs) else "python"

    def _explain(
        self, values: np.ndarray, duration: float, stopped: tuple[int, int], out: SensitivityResults
    ) -> None:
        """Raise the error of a run that stopped at tick k: the plain run's own, when the values
        are at fault (it names the block), else a SensitivityError naming the derivative."""
        from blocks.design.parameters import with_values
        from blocks.engine.simulator import Simulator

        k, _fault = stopped
        plain = Simulator(
            with_values(self.diagram, self.parameters, values),
            base_step=self.base_step,
            engine="python",
        )
        dt = plain.base_step
        try:
            plain.run(min(duration, k * dt))
        except SimulationError as exc:
            exc.results = out
            raise
        raise SensitivityError(
            f"t = {k * dt:g} s (tick {k}): a derivative with respect to "
            f"{' or '.join(self.names)} is not finite (the run is not differentiable there: "
            "a square root or a logarithm at 0, a division by zero in a derivative); the run "
            "stopped there, keeping the rows before",
            time=k * dt,
            results=out,
        )


#: Tangent programs kept for other points of a study (of other structures: a branch taken).
_KEPT = 4


def _pattern(probed: Probed) -> frozenset:
    """Which constants depend on which parameters: with the structure, what makes the tangent
    program's structure."""
    return frozenset(
        (key, tuple(d is not None for d in derivatives))
        for key, derivatives in probed.constants.items()
    )


@dataclass
class _Prepared:
    """A tangent program ready to run, and the trace whose constants it was made with.

    ``loop`` is the compiled loop once built; ``at(probed)`` is the same program with the
    constants of another trace of the same structure.
    """

    trace: DiagramTrace
    pattern: frozenset
    extended: DiagramTrace
    programs: list[TangentProgram]
    engine: str
    loop: Any = None
    table: Any = None
    probed: Probed | None = None

    def at(self, probed: Probed) -> _Prepared:
        """This program at the constants of ``probed`` (a trace of the same structure)."""
        return replace(self, probed=probed)

    def compiled_loop(self) -> Any:
        """The compiled loop, with the constants of the trace it is at."""
        from blocks.engine.trace.numba_source import build_compiled_loop

        if self.loop is None:
            self.loop = build_compiled_loop(self.extended)
        if self.probed is None:
            return self.loop
        return replace(self.loop, **self._constants(self.probed))

    def _constants(self, probed: Probed) -> dict[str, np.ndarray]:
        """The compiled loop's constant tables (its frame's shared and per-member parts, and
        ``C``) at ``probed``'s constants."""
        table = self.loop.cut.constants
        shared = list(table.shared)
        member = [np.asarray(c) for c in table.member]
        for (k, node), name in table.names.items():
            value = self._value(k, node, probed)
            if name.startswith("c"):
                shared[int(name[1:])] = float(value)
            else:
                member[int(name[1:])] = np.asarray(value, dtype=float)
        arrays = list(table.arrays)
        member_arrays = list(table.member_arrays)
        for (k, node), (name, j) in table.array_names.items():
            value = np.asarray(self._value(k, node, probed), dtype=float)
            if name.startswith("ca"):
                arrays[j] = value.reshape(-1)
            else:
                member_arrays[j] = value.reshape(value.shape[0], -1)
        at = replace(table, shared=shared, member=member, arrays=arrays,
                     member_arrays=member_arrays)  # fmt: skip
        cut = replace(self.loop.cut, constants=at)
        return {"shared": cut.shared(), "member": cut.member(self.loop.member.shape[0]),
                "arrays": cut.arrays()}  # fmt: skip

    def _value(self, k: int, node: int, probed: Probed) -> Any:
        origin = self.programs[k].origins[node]
        if origin[0] == "value":
            return probed.trace.programs[k].program.nodes[origin[1]].attr
        if origin[0] == "tangent":
            return probed.constants[(k, origin[1])][origin[2]]
        return self.extended.programs[k].program.nodes[node].attr


def recording(diagram: Diagram, signals: Sequence[str]) -> Diagram:
    """``diagram`` with one recorder of ``signals`` instead of its own recorders (its blocks
    shared, wired again)."""
    from blocks.engine.recorder import Recorder

    out = Diagram(diagram.name, diagram.description)
    for name, block in diagram.blocks.items():
        if not isinstance(block, Recorder):
            out.add(name, block)
    for wire in diagram.connections:
        if wire.target.block in out.blocks:
            out.connect(wire.source, wire.target)
    out.hierarchy = diagram.hierarchy
    out.record(*dict.fromkeys(signals))
    return out


def sensitivities(
    simulator: Any,
    parameters: Sequence[str | Parameter],
    duration: float,
    values: Sequence[float] | None = None,
    *,
    engine: str = "auto",
) -> SensitivityResults:
    """Run ``simulator``'s diagram for ``duration`` s with the derivatives of every recorded
    signal with respect to ``parameters`` (``block.param`` names; see :class:`Sensitivities`).

    ``simulator`` is a :class:`~blocks.engine.simulator.Simulator` (its diagram and base step
    are used) or a :class:`~blocks.engine.diagram.Diagram`.
    """
    if isinstance(simulator, Diagram):
        diagram, base_step = simulator, None
    else:
        diagram, base_step = simulator.diagram, simulator.base_step
    return Sensitivities(diagram, parameters, base_step=base_step, engine=engine).run(
        duration, values
    )


# -- running the tangent program ---------------------------------------------------------------


def _compiling_pays(extended: DiagramTrace, n_ticks: int) -> bool:
    """The engine's cost model: compile when getting the program costs less than it saves over
    ``n_ticks`` (of all the runs expected)."""
    from blocks.engine.engines import COSTS, estimate

    nodes = sum(len(p.program.nodes) for p in extended.programs) / max(1, len(extended.programs))
    if (COSTS.python_node_tick - COSTS.compiled_node_tick) * nodes * n_ticks < COSTS.load_cached:
        return False  # not even loading it pays: no need to write its sources
    return estimate(extended, n_ticks).pays


def _initial(probed: Probed) -> tuple[np.ndarray, np.ndarray]:
    """The initial flat states and held values of the tangent program, tangents included."""
    X = np.concatenate([probed.states, probed.d_states.reshape(-1)])
    V = np.concatenate([probed.values, probed.d_values.reshape(-1)])
    return X, V


def recorder_ticks(plan: ExecutionPlan, name: str, k0: int, k1: int) -> np.ndarray:
    """The ticks in [k0, k1) at which recorder ``name`` logs a row."""
    slot = plan.slots[name]
    first = max(k0, slot.offset)
    first += (slot.offset - first) % slot.period
    return np.arange(first, k1, slot.period, dtype=np.int64)


#: Ticks per call of the compiled loop (the row buffers of one call stay small).
_CHUNK = 100_000


def _run_compiled(
    owner: Sensitivities, prepared: _Prepared, probed: Probed, n_ticks: int
) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], tuple[int, int] | None]:
    loop = prepared.compiled_loop()
    plan = prepared.extended.plan
    names = list(plan.diagram.blocks)
    X0, V0 = _initial(probed)
    X, V = X0[None, :].copy(), V0[None, :].copy()
    kept: dict[str, list] = {names[r]: [] for r in loop.recorders}
    k, stopped = 0, None
    while k < n_ticks:
        k1 = min(n_ticks, k + _CHUNK)
        hits = [recorder_ticks(plan, names[r], k, k1) for r in loop.recorders]
        records = loop.record_buffers(1, [len(h) for h in hits])
        counts = np.zeros((1, len(loop.recorders)), dtype=np.int64)
        stop = np.zeros((1, 2), dtype=np.int64)
        N = np.zeros_like(X)
        loop.run(k, k1, plan.base_step, X, V, N, records, counts, stop)
        reached = int(stop[0, 0])
        for n, r in enumerate(loop.recorders):
            done = hits[n][hits[n] < reached]
            kept[names[r]].append((done, records[n][0, : len(done)]))
        if stop[0, 1] != 0:
            stopped = (reached, int(stop[0, 1]))
            break
        k = k1
    rows = {name: _joined(parts) for name, parts in kept.items()}
    return rows, stopped


def _run_python(
    owner: Sensitivities, prepared: _Prepared, probed: Probed, n_ticks: int
) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], tuple[int, int] | None]:
    from blocks.engine.trace.python_source import TickInterrupted, build_python_loop

    extended = prepared.extended
    if prepared.probed is not None:  # the program at other constants: generated again
        extended, _ = tangent_trace(probed.trace, len(owner.parameters), probed.constants)
    loop = build_python_loop(extended)
    plan = extended.plan
    names = list(plan.diagram.blocks)
    recorders = sorted({r for tick in extended.programs for r, _ in tick.records})
    logs: list[Any] = [None] * len(names)
    for r in recorders:
        logs[r] = []
    X0, V0 = _initial(probed)
    X, V, N = X0.tolist(), V0.tolist(), []
    try:
        k, fault = loop.run(0, n_ticks, plan.base_step, X, V, logs, N)
    except TickInterrupted as exc:  # a block raised: the plain run names it
        k, fault = exc.k, -3
    stopped = None if fault == 0 else (k, fault)
    rows = {}
    p = len(owner.parameters)
    for r in recorders:
        width = 1 + sum(plan.diagram.blocks[names[r]].widths) * (1 + p)
        data = np.asarray(logs[r], dtype=float).reshape(len(logs[r]), width)
        rows[names[r]] = (data[:, 0].astype(np.int64), data[:, 1:])
    return rows, stopped


_RUNNERS = {"compiled": _run_compiled, "python": _run_python}


def _joined(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    if len(parts) == 1:
        return parts[0]
    ticks = np.concatenate([t for t, _ in parts])
    rows = np.concatenate([r for _, r in parts], axis=0)
    return ticks, rows


def _assemble(
    plan: ExecutionPlan,
    rows: dict[str, tuple[np.ndarray, np.ndarray]],
    p: int,
    duration: float,
    status: str,
    meta: dict[str, Any],
    names: tuple[str, ...],
    values: np.ndarray,
) -> SensitivityResults:
    """The values as a plain run's :class:`Results`, the derivatives per signal beside them."""
    logs: dict[str, RecordLog] = {}
    tangents: dict[str, np.ndarray] = {}
    for name in plan.recorders:
        width = sum(plan.diagram.blocks[name].widths)
        ticks, data = rows.get(name, (np.zeros(0, dtype=np.int64), np.zeros((0, width * (1 + p)))))
        log = RecordLog(step=plan.base_step)
        log.add_block(ticks, np.ascontiguousarray(data[:, :width]))
        logs[name] = log
        # (rows, parameters, width) -> per signal (rows, width, parameters)
        tangents[name] = data[:, width:].reshape(len(ticks), p, width)
    results = build_results(
        plan=plan,
        logs=logs,
        wall_time=0.0,
        status=status,
        duration=duration,
        metadata=meta,
        error=None,
    )
    derivatives: dict[str, np.ndarray] = {}
    keys = iter(results.signals)
    for name in plan.recorders:
        lo = 0
        recorder = plan.diagram.blocks[name]
        for width in recorder.widths:
            part = tangents[name][:, :, lo : lo + width]
            derivatives[next(keys)] = np.ascontiguousarray(part.transpose(0, 2, 1))
            lo += width
    return SensitivityResults(results, names, values, derivatives, meta)


__all__ = ["Sensitivities", "SensitivityResults", "sensitivities"]
