"""LTI blocks: any python-control system, discretized at the block's period or integrated.

The block keeps the python-control objects: ``system`` as written and
``discrete_system`` as simulated (a ``StateSpace`` with ``dt`` equal to the
block's period), or, for a continuous block, ``continuous_realization`` (the
``StateSpace`` whose states the run's solver integrates). Analysis
(``control.bode_plot``, ``control.poles``, ...) works on exactly what the
simulator runs (``simulated_system``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block, Port
from blocks.errors import ParameterError
from blocks.library.lazy_import import control
from blocks.library.registry import register
from blocks.library.sampling import METHODS
from blocks.library.sampling_cache import sampled

#: The method that samples nothing: the run's solver integrates ẋ = A x + B u.
CONTINUOUS = "continuous"


@dataclass(frozen=True)
class Matrices:
    """A state space as plain arrays: ẋ = A x + B u, y = C x + D u (continuous), or,
    with ``sampled``, x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k] at the block's dt.

    A block that knows its equations (the Figure 1 filters, a discrete transfer
    function's realization) gives these to :class:`LTI` instead of a python-control
    system, so that python-control (about two seconds of CPU to import) is imported
    only when someone asks for the block's python-control objects (``system``,
    ``discrete_system``: to analyse it): checking, drawing and running need none.
    Sampled matrices run as they are; continuous ones are sampled with scipy.linalg
    (:mod:`blocks.library.sampling`, the same bits as ``control.sample_system``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    sampled: bool = False

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A, B, C, D as float arrays."""
        return tuple(np.asarray(m, dtype=float) for m in (self.A, self.B, self.C, self.D))


@register("lti")
class LTI(Block):
    """A linear time-invariant system, x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k].

    Or, with ``method: continuous``, the continuous system itself, ẋ = A x + B u,
    y = C x + D u, its state integrated by the run's solver between ticks: nothing is
    sampled, the input is not held. A continuous block takes a continuous system only.

    Parameters
    ----------
    system
        A ``control.StateSpace`` or ``control.TransferFunction``, SISO or MIMO.
        A continuous system (dt = 0) is discretized at ``dt``, or integrated (method
        ``continuous``); a discrete one must have dt equal to ``dt`` (or dt = True,
        meaning "the block's period").
    dt
        Sample period, s; defaults to the period of a discrete ``system``. Not given
        (or 0) with method ``continuous``.
    method
        Discretization of a continuous system: ``zoh`` (default), ``foh`` or ``tustin``;
        or ``continuous``: not discretized, integrated by the run's solver.
    inputs
        Input port names and widths, splitting the system's inputs in order;
        default one port ``u`` with all of them.
    outputs
        Output port names and widths, splitting the system's outputs in order;
        default one port ``y``.
    x0
        Initial state of the realization (discrete, or continuous); default zeros.

    A transfer function is realized as a state space before it is sampled or
    integrated, so the states of the simulation are those of ``control.ss(system)``.
    Feedthrough follows from D (of the discrete system, or of the continuous one):
    an output port depends directly on an input port when D has a non-zero entry
    between them.
    """

    def __init__(
        self,
        system: Any,
        dt: float | None = None,
        method: str = "zoh",
        inputs: Mapping[str, int] | None = None,
        outputs: Mapping[str, int] | None = None,
        x0: Sequence[float] | None = None,
    ) -> None:
        plain = isinstance(system, Matrices)
        if not plain and not isinstance(system, (control.StateSpace, control.TransferFunction)):
            raise ParameterError(
                "lti: system must be a control.StateSpace or TransferFunction, "
                f"got {type(system).__name__}"
            )
        if not isinstance(method, str) or method not in (*METHODS, CONTINUOUS):
            raise ParameterError(
                f"lti: method must be one of {', '.join([*METHODS, CONTINUOUS])}, got {method!r}"
            )
        self._system = None if plain else system
        self._plain: Matrices | None = system if plain else None
        self.method = method
        self.inputs = dict(inputs) if inputs is not None else None
        self.outputs = dict(outputs) if outputs is not None else None
        self.x0 = x0
        #: Whether the run's solver integrates the system (nothing is sampled).
        self.continuous_time: bool = _is_continuous(system, dt, method)
        self._discrete: control.StateSpace | None = None
        self._realization: control.StateSpace | None = None
        self._simulated: tuple[np.ndarray, ...] | None = None
        if self.continuous_time:
            self.dt = dt
        else:
            self.dt = dt = _period(system, dt)
        if plain:
            # What runs is known without python-control: the matrices as given, or
            # sampled with scipy.linalg (blocks.library.sampling, kept in the compile cache by
            # blocks.library.sampling_cache). A zero-order hold keeps
            # C and D (and so the feedthrough), so it is sampled when it first runs.
            if self.continuous_time or system.sampled:
                self._simulated = system.arrays()
            elif method != "zoh":
                self._simulated = sampled(*system.arrays(), dt, method)
            A, B, C, D = self._simulated or system.arrays()
            n = A.shape[0]
        else:
            A, B, C, D = self.matrices
            n = A.shape[0]
        in_ports = _split(self.inputs, B.shape[1], "u", "inputs")
        out_ports = _split(self.outputs, C.shape[0], "y", "outputs")
        self._n = n
        self._state0 = _initial(x0, self._n)
        self._out_bounds = _bounds(out_ports)
        super().__init__(
            inputs=in_ports,
            outputs=out_ports,
            feedthrough=_feedthrough(D, in_ports, out_ports),
            sample_time=None if self.continuous_time else dt,
            continuous_states=self._n if self.continuous_time else 0,
        )

    @property
    def system(self) -> Any:
        """The system as written: a ``control.StateSpace`` or ``TransferFunction``."""
        if self._system is None:
            p = self._plain
            self._system = control.ss(p.A, p.B, p.C, p.D, self.dt if p.sampled else 0)
        return self._system

    @property
    def discrete_system(self) -> control.StateSpace | None:
        """The sampled system that runs (None for a continuous block)."""
        if self.continuous_time:
            return None
        if self._discrete is None and self._plain is not None and self._plain.sampled:
            self._discrete = control.ss(*self.matrices, self.dt)  # what runs, as given
        if self._discrete is None:
            ss = realize(self.system)
            if control.isctime(ss, strict=True):
                self._discrete = control.sample_system(ss, self.dt, method=self.method)
            else:
                self._discrete = control.ss(ss.A, ss.B, ss.C, ss.D, self.dt)
        return self._discrete

    @property
    def continuous_realization(self) -> control.StateSpace | None:
        """The continuous state space that runs (None for a sampled block)."""
        if not self.continuous_time:
            return None
        if self._realization is None:
            self._realization = realize(self.system)
        return self._realization

    @property
    def simulated_system(self) -> control.StateSpace:
        """The state space that runs: ``discrete_system``, or ``continuous_realization``."""
        return self.continuous_realization if self.continuous_time else self.discrete_system

    @property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A, B, C, D of the system as simulated (discrete or continuous), as float arrays."""
        if self._simulated is None and self._plain is not None:  # a zero-order hold of them
            self._simulated = sampled(*self._plain.arrays(), self.dt, self.method)
        if self._simulated is None:
            d = self.simulated_system
            self._simulated = tuple(np.asarray(m, dtype=float) for m in (d.A, d.B, d.C, d.D))
        return self._simulated  # type: ignore[return-value]

    @cached_property
    def _AB(self) -> ops.Array:
        """[A B]: x[k+1] = [A B] [x; u] (or ẋ, continuous)."""
        A, B, _, _ = self.matrices
        return ops.array(np.hstack([A, B]))

    @cached_property
    def _outputs(self) -> list[tuple[tuple[int, ...], ops.Array | None, int]]:
        """Per output port: the input ports it feeds through from, [C D] over the state and
        those inputs (None when there is nothing: y = 0), and its width.

        An output reads no input it does not feed through from (a zero block of D), so a
        value that is not there yet (a NaN, or the output of a block later in the tick)
        never reaches it, not even as 0 · u.
        """
        _, _, C, D = self.matrices
        inputs = _bounds(list(self.input_ports))
        result = []
        for port, (r0, r1) in zip(self.output_ports, self._out_bounds, strict=True):
            feeds = self.feedthrough_map[port.name]
            reads = tuple(i for i, p in enumerate(self.input_ports) if p.name in feeds)
            M = np.hstack([C[r0:r1], *(D[r0:r1, slice(*inputs[i])] for i in reads)])
            result.append((reads, ops.array(M) if M.size else None, r1 - r0))
        return result

    @property
    def discrete_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A, B, C, D of the sampled system as simulated, as float arrays."""
        if self.continuous_time:
            raise ParameterError(
                "lti: the block is continuous (nothing is sampled); its matrices are `matrices`"
            )
        return self.matrices

    @property
    def continuous_system(self) -> Any:
        """The system as written, when it is continuous (else None)."""
        if self._plain is not None:
            return None if self._plain.sampled else self.system
        return self.system if control.isctime(self.system, strict=True) else None

    def initial_state(self) -> tuple:
        return self._state0

    def output(self, t, state, inputs):
        ports = []
        for reads, CD, width in self._outputs:  # y = C x + D u, port by port
            if CD is None:
                ports.append((0.0,) * width)
            else:
                ports.append(tuple(CD @ ops.concat(state, *(inputs[i] for i in reads))))
        return tuple(ports)

    def update(self, t, state, inputs):
        if self.continuous_time or not self._n:  # the solver moves the state between ticks
            return state
        return tuple(self._AB @ ops.concat(state, *inputs))  # x[k+1] = A x + B u

    def derivatives(self, t, state, inputs):
        """ẋ = A x + B u of the continuous realization (units of the state per s)."""
        return tuple(self._AB @ ops.concat(state, *inputs))


def realize(system: Any) -> control.StateSpace:
    """A state-space realization of ``system`` (a StateSpace is returned as it is).

    A MIMO transfer function is realized channel by channel (each SISO entry on
    its own states, outputs summed) when python-control cannot do it without
    Slycot: not minimal, but exact, and what runs is the realization returned.
    """
    if isinstance(system, control.StateSpace):
        return system
    try:
        return control.ss(system)
    except control.ControlMIMONotImplemented:
        pass
    p, m = system.noutputs, system.ninputs
    blocks = [
        [control.ss(control.tf(system.num[i][j], system.den[i][j], system.dt)) for j in range(m)]
        for i in range(p)
    ]
    n = sum(b.nstates for row in blocks for b in row)
    A, B, C, D = np.zeros((n, n)), np.zeros((n, m)), np.zeros((p, n)), np.zeros((p, m))
    k = 0
    for i in range(p):
        for j in range(m):
            b = blocks[i][j]
            r = slice(k, k + b.nstates)
            A[r, r], B[r, j], C[i, r] = b.A, b.B[:, 0], b.C[0, :]
            D[i, j] = b.D[0, 0]
            k += b.nstates
    return control.ss(A, B, C, D, system.dt)


def continuous_when_zero(where: str, dt: Any, method: Any) -> tuple[Any, Any]:
    """(dt, method) for :class:`LTI` of a block whose ``dt`` 0 means continuous.

    Simulink's convention, for the Figure 1 filters: dt 0 (or method ``continuous``)
    gives (None, ``continuous``); with dt 0 the method must be the default ``zoh``
    (which then discretizes nothing) or ``continuous``. Other values pass unchanged.
    """
    zero = dt is not None and not isinstance(dt, bool) and _number(dt) == 0.0
    if not zero and method != CONTINUOUS:
        return dt, method
    if zero and method not in ("zoh", CONTINUOUS):
        raise ParameterError(
            f"{where}: dt 0 means continuous, but method {method!r} discretizes: give a "
            "period, or method continuous"
        )
    if not zero and dt is not None:
        raise ParameterError(
            f"{where}: method continuous has no sample period, but dt is {dt!r} (give 0)"
        )
    return None, CONTINUOUS


def _is_continuous(system: Any, dt: Any, method: str) -> bool:
    """Whether the block integrates ``system`` (method continuous); checks that it can.

    ParameterError for a discrete system integrated, or a period given with method
    ``continuous`` (dt must be left out, or 0).
    """
    if method != CONTINUOUS:
        return False
    if dt is not None and (isinstance(dt, bool) or _number(dt) != 0.0):
        raise ParameterError(
            f"lti: method continuous has no sample period, but dt is {dt!r} (leave it out, or 0)"
        )
    plain = isinstance(system, Matrices)
    if system.sampled if plain else control.isdtime(system, strict=True):
        period = "" if plain else f" (dt = {system.dt})"
        raise ParameterError(
            f"lti: a continuous block integrates a continuous system, but the system is "
            f"discrete{period}; give dt, the block's period, to run it sampled"
        )
    return True


def _number(value: Any) -> float:
    """``value`` as a float, NaN if it is none."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _period(system: Any, dt: float | None) -> float:
    if dt is not None:
        dt = _seconds(dt)
    sys_dt = 0 if isinstance(system, Matrices) else system.dt
    if sys_dt in (0, None) or (sys_dt is not True and float(sys_dt) == 0.0):
        if dt is None:
            raise ParameterError("lti: a continuous system needs dt, the block's sample period")
        return float(dt)
    if sys_dt is True:
        if dt is None:
            raise ParameterError("lti: the system's dt is True (unspecified): give dt")
        return float(dt)
    if dt is not None and abs(float(dt) - float(sys_dt)) > 1e-12 * float(sys_dt):
        raise ParameterError(
            f"lti: the discrete system has dt = {sys_dt}, but the block's dt is {dt}"
        )
    return float(sys_dt)


def _split(spec: Mapping[str, int] | None, total: int, default: str, kind: str) -> list[Port]:
    if spec is None:
        return [Port(default, total)] if total else []
    ports = [Port(name, int(w)) for name, w in spec.items()]
    if sum(p.width for p in ports) != total:
        raise ParameterError(
            f"lti: the {kind} widths {[p.width for p in ports]} add up to "
            f"{sum(p.width for p in ports)}, but the system has {total} {kind}"
        )
    return ports


def _bounds(ports: list[Port]) -> list[tuple[int, int]]:
    bounds, lo = [], 0
    for p in ports:
        bounds.append((lo, lo + p.width))
        lo += p.width
    return bounds


def _seconds(dt: Any) -> float:
    """The block's period as a positive finite float, else ParameterError naming dt."""
    try:
        period = float(dt)
    except (TypeError, ValueError):
        period = math.nan
    if not (math.isfinite(period) and period > 0):
        raise ParameterError(
            f"lti: dt must be a positive number of seconds, got {dt!r}"
            + (" (a continuous lti has method continuous)" if period == 0.0 else "")
        )
    return period


def _feedthrough(D: np.ndarray, ins: list[Port], outs: list[Port]) -> dict[str, list[str]]:
    result: dict[str, list[str]] = {}
    for out, (r0, r1) in zip(outs, _bounds(outs), strict=True):
        result[out.name] = [
            inp.name
            for inp, (c0, c1) in zip(ins, _bounds(ins), strict=True)
            if np.any(D[r0:r1, c0:c1] != 0)
        ]
    return result


def _initial(x0: Sequence[float] | None, n: int) -> tuple:
    if x0 is None:
        return (0.0,) * n
    values = np.asarray(x0, dtype=float).reshape(-1)
    if values.size != n:
        raise ParameterError(f"lti: x0 has {values.size} entries, the realization has {n} states")
    return tuple(float(v) for v in values)
