"""Every block type of the library as a case to generate, its input ranges, and what is refused.

One table for the FMU export's tests (tests/fmu/test_export_every_block.py) and the
standalone C's (tests/codegen): each case is a block instance with non-default
parameters and the range of its random inputs; ``REFUSED`` the blocks that cannot be
generated as C, with the start of the reason. A test module that uses the cases
reading a file (``from_file``) imports the fixture ``samples_folder`` too.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import control
import numpy as np
import pytest

from blocks.engine import Diagram, Simulator
from blocks.engine.block import Block
from blocks.library import block_class

#: The sample period of the cases and the tick of their runs, s.
DT = 0.01
TICKS = 200


class RandomSource(Block):
    """A new random value every hit: row round(t/dt) of ``values`` (the same in every run)."""

    traceable = False

    def __init__(self, values: np.ndarray, dt: float = DT) -> None:
        self.values = np.asarray(values, dtype=float)
        self.dt = dt
        super().__init__(outputs={"y": self.values.shape[1]}, feedthrough=False, sample_time=dt)

    def output(self, t, state, inputs):
        return (tuple(float(v) for v in self.values[round(t / self.dt)]),)


def make(type_name: str, **parameters) -> Callable[..., Block]:
    """A factory of the block ``type_name`` with ``parameters``, any of them replaced by keyword."""
    return lambda **changed: block_class(type_name)(**{**parameters, **changed})


@dataclass(frozen=True)
class Case:
    """A block instance to export: its factory, input ranges and which FMI versions to try."""

    build: Callable[..., Block]
    #: Random input range (lo, hi) by input port (scalars or one per component); default ±1.
    ranges: dict = field(default_factory=dict)
    fmi3: bool = False
    #: Whether the outputs stay constant over the run (a constant block).
    steady: bool = False


#: The folder of this module's sample table: a temporary folder of pytest's, set by the fixture.
_SAMPLES: list[Path] = []


@pytest.fixture(scope="module", autouse=True)
def samples_folder(tmp_path_factory):
    """Where ``sample_file`` writes (pytest removes it; an atexit hook does not run in a worker)."""
    _SAMPLES.append(tmp_path_factory.mktemp("from-file"))
    yield
    _SAMPLES.clear()
    sample_file.cache_clear()
    long_sample_file.cache_clear()


@functools.cache
def sample_file() -> str:
    """A small CSV table (t from 0 to 1.5 s, columns a and b), written once per module."""
    folder = _SAMPLES[-1]
    t = np.linspace(0.0, 1.5, 13)
    path = folder / "samples.csv"
    rows = np.column_stack([t, np.sin(4.0 * t), 1.0 + t**2])
    np.savetxt(path, rows, delimiter=",", header="t,a,b", comments="")
    return str(path)


@functools.cache
def long_sample_file() -> str:
    """A table of 3,000 samples (t from 0 to 2 s, one column x), written once per module."""
    t = np.linspace(0.0, 2.0, 3_000)
    path = _SAMPLES[-1] / "long.csv"
    np.savetxt(path, np.column_stack([t, np.sin(9.0 * t)]), delimiter=",", header="t,x",
               comments="")  # fmt: skip
    return str(path)


def from_file(**parameters) -> Callable[..., Block]:
    """``make("from_file", ...)`` of the table ``sample_file``."""
    return lambda **changed: block_class("from_file")(
        file=sample_file(), **{**parameters, **changed}
    )


SS = control.ss([[0.9, 0.1], [-0.2, 0.8]], [[1.0, 0.0], [0.5, 1.0]], [[1.0, -1.0]], [[0.2, 0.0]])
MIMO = control.tf(
    [[[1.0], [2.0, 1.0]], [[0.5, 0.0], [1.0]]],
    [[[1.0, 1.0], [1.0, 4.0, 3.0]], [[1.0, 2.0], [1.0, 0.5]]],
)

CASES: dict[str, Case] = {
    "gain_scalar": Case(make("gain", K=2.5, width=3)),
    "gain_matrix": Case(make("gain", K=[[1.5, -2.0, 0.25], [0.5, 3.0, -1.0]]), fmi3=True),
    "sum": Case(make("sum", signs="+-+", width=2)),
    "product": Case(make("product", ops="*/*", width=2), {"u2": (0.5, 2.0)}),
    "saturation": Case(make("saturation", lower=[-0.3, -0.5], upper=[0.4, 0.2], width=2)),
    "constant": Case(make("constant", value=[1.5, -2.25]), steady=True),
    "unit_delay": Case(make("unit_delay", width=2, initial=[0.7, -0.3], dt=DT)),
    # Slower than the diagram's tick: the FMU steps at 0.02 s in a 0.01 s run.
    "unit_delay_slow": Case(make("unit_delay", initial=0.3, dt=2 * DT)),
    # Offset hits: the FMU's base step is 0.01 s, the hold samples every third tick.
    "zero_order_hold": Case(make("zero_order_hold", dt=3 * DT, width=2, offset=DT), fmi3=True),
    "integrator_forward_euler": Case(
        make("integrator", K=[2.0, -0.5], dt=DT, initial=[0.1, 0.2], lower=-0.3, upper=0.5, width=2)
    ),
    "integrator_backward_euler_reset": Case(
        make(
            "integrator",
            K=1.5,
            dt=DT,
            method="backward_euler",
            initial=0.1,
            lower=-0.2,
            upper=0.3,
            reset=True,
        ),
        {"reset": (0.0, 0.8)},
    ),
    "integrator_trapezoidal": Case(
        make(
            "integrator",
            K=[5.0, -4.0],
            dt=DT,
            method="trapezoidal",
            initial=-0.05,
            lower=[-0.1, -0.3],
            upper=[0.15, 0.2],
            width=2,
        ),
    ),
    "lti_state_space_zoh": Case(make("lti", system=SS, dt=DT, x0=[0.3, -0.1])),
    "lti_transfer_function_tustin": Case(
        make("lti", system=control.tf([1.0, 2.0], [1.0, 3.0, 5.0]), dt=DT, method="tustin")
    ),
    "lti_discrete_transfer_function": Case(
        make("lti", system=control.tf([0.3, -0.1], [1.0, -1.2, 0.5], DT))
    ),
    "lti_mimo_ports": Case(
        make(
            "lti",
            system=MIMO,
            dt=DT,
            method="foh",
            inputs={"a": 1, "b": 1},
            outputs={"p": 1, "q": 1},
        ),
    ),
    "impedance_filter": Case(
        make("impedance_filter", M=2.0, B=[[12.0, 1.0], [1.0, 8.0]], K=30.0, dt=DT, method="foh"),
        {"F_error": (-5.0, 5.0)},
        fmi3=True,
    ),
    "lambda_filter": Case(make("lambda_filter", Kp=20.0, Kv=10.0, lam=12.0, dt=DT)),
    "pid": Case(
        make(
            "pid",
            Kp=2.0,
            Ki=1.5,
            Kd=0.05,
            Tf=0.05,
            dt=DT,
            lower=-1.5,
            upper=1.2,
            method="trapezoidal",
        ),
        fmi3=True,
    ),
    "pid_vector_backward_euler": Case(
        make(
            "pid",
            Kp=[2.0, 0.5],
            Ki=[1.0, 3.0],
            Kd=[0.02, 0.0],
            Tf=0.04,
            dt=DT,
            lower=[-1.0, -0.5],
            upper=[1.0, 0.7],
            method="backward_euler",
            width=2,
        )
    ),
    "lookup_table_linear": Case(
        make(
            "lookup_table",
            breakpoints=[-1.0, -0.2, 0.3, 1.0],
            values=[0.5, -1.0, 2.0, 0.0],
            extrapolation="linear",
            width=2,
        ),
        {"u": (-1.5, 1.5)},
    ),
    "lookup_1d": Case(
        make("lookup_1d", breakpoints=[-1.0, 0.0, 2.0], values=[3.0, -1.0, 0.5]),
        {"u": (-2.0, 3.0)},
    ),
    "lookup_table_clip": Case(
        make("lookup_table", breakpoints=[0.0, 0.5, 0.75, 2.0], values=[1.0, -0.5, 0.25, 3.0]),
        {"u": (-0.5, 2.5)},
    ),
    "sine": Case(make("sine", amplitude=1.5, frequency=2.3, phase=0.4, bias=-0.2, width=2)),
    "step": Case(make("step", step_time=0.555, initial=[0.5, -1.0], final=[2.0, 3.0], width=2)),
    "trajectory": Case(
        make(
            "trajectory",
            xd=["a + 0.2*sin(2*pi*t)", "0.1*cos(3*t)*t", "exp(-t)*sqrt(1 + t)"],
            constants={"a": 0.4},
            dt=DT,
        ),
    ),
    "trajectory_every_tick": Case(make("trajectory")),
    # 1e6·t shows a time off by one rounding: the FMU's t must be k·h, as the engine's
    # (0.01 added up 12 times is 0.11999999999999998, not 12 · 0.01 = 0.12).
    "trajectory_time": Case(make("trajectory", xd=["1e6*t", "1e6*t*t"], dt=DT)),
    "mux": Case(make("mux", widths=[2, 1, 3])),
    "demux": Case(make("demux", widths=[3, 1, 2])),
    "adaptive_impedance_controller": Case(
        make(
            "adaptive_impedance_controller",
            Kp=[[30.0, 2.0], [2.0, 25.0]],
            Kv=12.0,
            Gamma=0.8,
            l1=0.9,
            l2=1.1,
            g=9.7,
            theta0=[0.9, 1.1],
            dt=DT,
        ),
        {"q": (0.3, 1.2)},  # away from q2 = 0, where the controller's J⁻¹ does not exist
    ),
    "two_link_arm": Case(
        make("two_link_arm", dt=DT, ke=800.0, be=12.0, x1e=0.6, m2=1.2, substeps=3),
        {"Fa": ([1.0, 8.0], [5.0, 16.0])},  # pushes it into the wall, not to a singularity
        fmi3=True,
    ),
    "noise": Case(
        make("noise", mean=[0.5, -1.0], variance=[2.0, 0.25], dt=DT, seed=99, width=2),
        fmi3=True,
    ),
    "noise_power": Case(make("noise", mean=0.25, power=0.003, dt=DT, seed=7)),
    # The blocks engineers reach for (tests/library/test_reach_for_blocks.py).
    "abs": Case(make("abs", width=2)),
    "min": Case(make("min", count=3, width=2)),
    "max_over_components": Case(make("max", count=1, width=3)),
    "dead_zone": Case(make("dead_zone", lower=[-0.4, -0.1], upper=[0.2, 0.5], width=2)),
    "quantizer": Case(make("quantizer", q=[0.25, 0.1], width=2), {"u": (-3.0, 3.0)}),
    "switch": Case(make("switch", threshold=0.2, criterion=">", width=2)),
    "selector": Case(make("selector", indices=[2, 0, 2], width=3)),
    "rate_limiter": Case(
        make("rate_limiter", rising=[20.0, 5.0], falling=-8.0, dt=DT, initial=0.3, width=2),
        fmi3=True,
    ),
    "relay": Case(
        make("relay", on_threshold=0.3, off_threshold=-0.2, on_value=2.0, off_value=-1.0),
        fmi3=True,
    ),
    "backlash": Case(make("backlash", deadband=[0.5, 0.2], initial=0.1, dt=2 * DT, width=2)),
    "transport_delay": Case(
        make("transport_delay", ticks=4, initial=[0.5, -0.5], dt=DT, width=2), fmi3=True
    ),
    "moving_average": Case(make("moving_average", samples=5, initial=0.2, width=2)),
    "first_order_hold": Case(make("first_order_hold", dt=5 * DT, initial=0.4, width=2)),
    "first_order_hold_interpolate": Case(
        make("first_order_hold", dt=3 * DT, method="interpolate", initial=-0.2)
    ),
    "lookup_2d": Case(
        make(
            "lookup_2d",
            row_breakpoints=[-1.0, 0.0, 0.5],
            column_breakpoints=[-0.5, 0.25, 1.0],
            table=[[0.0, 1.0, -2.0], [1.5, -1.0, 0.5], [3.0, 0.25, 1.0]],
            width=2,
        ),
        {"u1": (-1.5, 1.0), "u2": (-1.0, 1.5)},
    ),
    "ramp": Case(make("ramp", slope=-1.5, start_time=0.555, initial=0.25, width=2)),
    "pulse": Case(make("pulse", amplitude=2.0, period=0.1, duty=0.3, delay=0.05)),
    "square": Case(make("square", amplitude=0.7, frequency=3.1, duty=0.4, phase=0.5, bias=0.1)),
    "chirp": Case(make("chirp", amplitude=1.5, f0=0.5, f1=8.0, T=1.5, phase=0.3, bias=-0.2)),
    # The blocks of tests/library/test_more_blocks.py (which exports every math function).
    "math_log10": Case(make("math", function="log10", width=2), {"u": (0.05, 20.0)}),
    "math_sign": Case(make("math", function="sign", width=2)),
    "divide": Case(make("divide", width=2), {"u2": (0.5, 2.0)}),
    "product_matrix": Case(
        make("product", ops="**", multiplication="matrix", shapes=[[2, 3], [3, 2]]), fmi3=True
    ),
    "discrete_transfer_fcn": Case(
        make(
            "discrete_transfer_fcn",
            num=[0.5, -0.2, 0.1],
            den=[1.0, -1.1, 0.4],
            dt=2 * DT,
            x0=[0.1, -0.2],
        ),
        fmi3=True,
    ),
    "from_file": Case(from_file(extrapolation="zero")),
    "from_file_hold": Case(from_file(columns=["b"], interpolation="hold")),
    # Long enough that the state, the table or the file is one array of the program: loops
    # in the generated C, the table in its constants.
    "transport_delay_long": Case(
        make("transport_delay", ticks=150, initial=[0.5, -0.5], dt=DT, width=2), fmi3=True
    ),
    "moving_average_long": Case(make("moving_average", samples=120, initial=0.2)),
    "lookup_1d_long": Case(
        make(
            "lookup_1d",
            breakpoints=np.linspace(-1.2, 1.2, 5_000).tolist(),
            values=np.sin(np.linspace(0.0, 40.0, 5_000)).tolist(),
            extrapolation="linear",
        ),
        {"u": (-1.5, 1.5)},
    ),
    "lookup_2d_large": Case(
        make(
            "lookup_2d",
            row_breakpoints=np.linspace(-1.0, 1.0, 12).tolist(),
            column_breakpoints=np.linspace(-1.0, 1.0, 20).tolist(),
            table=np.cos(np.arange(240.0)).reshape(12, 20).tolist(),
        ),
        {"u1": (-1.2, 1.2), "u2": (-1.2, 1.2)},
    ),
    "from_file_long": Case(
        lambda **changed: block_class("from_file")(file=long_sample_file(), **changed)
    ),
}


def base_step_of(block: Block) -> float | None:
    """The base step to export with: None for a sampled block, else the run's tick."""
    return None if block.sample_time is not None else DT


def one_block(block: Block) -> Diagram:
    d = Diagram("b")
    d.add("b", block)
    return d


def input_table(case: Case, block: Block, seed: int, ticks: int = TICKS) -> dict[str, np.ndarray]:
    """One row of random inputs per tick (``ticks`` + 1 rows) for each input port of ``block``."""
    rng = np.random.default_rng(seed)
    tables = {}
    for port in block.input_ports:
        lo, hi = case.ranges.get(port.name, (-1.0, 1.0))
        tables[port.name] = rng.uniform(lo, hi, (ticks + 1, port.width))
    return tables


def driven(block: Block, tables: dict[str, np.ndarray]) -> Diagram:
    """``block`` (as ``b``) with each input port driven by a :class:`RandomSource` of ``tables``."""
    d = Diagram("drive")
    d.add("b", block)
    for port, values in tables.items():
        d.add(f"in_{port}", RandomSource(values))
        d.connect(f"in_{port}.y", f"b.{port}")
    return d


def drive(block: Block, tables: dict[str, np.ndarray], names: list[str]):
    """Results of ``block`` (as ``b``) driven by ``tables``, its outputs ``names`` recorded."""
    d = driven(block, tables)
    d.record(*(f"b.{n}" for n in names))
    return Simulator(d, base_step=DT).run(TICKS * DT)


def _function():
    return block_class("function")(lambda t, u: (u,), inputs={"u": 1}, outputs={"y": 1}, dt=DT)


def _discrete_callable():
    return block_class("discrete_callable")(
        output=lambda t, s, u: (s,),
        update=lambda t, s, u: s,
        initial_state=(0.0,),
        outputs={"y": 1},
        dt=DT,
    )


CONTINUOUS = "is continuous; the solver is not generated as C"
PYTHON = "does not trace ({} runs Python code that is not traced); C needs traced math"
REFUSED: dict[str, tuple[Callable[[], Block], str]] = {
    "derivative": (make("derivative", tau=0.05), CONTINUOUS),
    "transfer_fcn": (make("transfer_fcn", num=[1.0], den=[1.0, 2.0]), CONTINUOUS),
    "integrator_continuous": (make("integrator", K=2.0, method="continuous"), CONTINUOUS),
    "lti_continuous": (
        make("lti", system=control.tf([1.0], [1.0, 1.0]), method="continuous"),
        CONTINUOUS,
    ),
    "impedance_filter_dt0": (make("impedance_filter", dt=0), CONTINUOUS),
    "lambda_filter_dt0": (make("lambda_filter", dt=0), CONTINUOUS),
    "adaptive_impedance_controller_dt0": (make("adaptive_impedance_controller", dt=0), CONTINUOUS),
    "two_link_arm_dt0": (make("two_link_arm", dt=0), CONTINUOUS),
    "function": (_function, PYTHON.format("FunctionBlock")),
    "discrete_callable": (_discrete_callable, PYTHON.format("DiscreteCallable")),
    "time_function": (make("time_function", function=math.sin), PYTHON.format("TimeFunction")),
    "recorder": (make("recorder", signals=["x.y"], widths=[1], dt=DT), "is a recorder"),
}
