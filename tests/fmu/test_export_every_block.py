"""Every block type that traces, exported as a native FMU, runs as the block itself does.

Each case is a block instance with non-default parameters. Its FMU (FMI 2.0, and
FMI 3.0 for some) must pass fmpy's validation, and the ``fmu`` block running it
must give the native block's outputs bit for bit (to 1e-12) when both are driven
by the same random input, a new value every tick, over 200 ticks. Blocks that
cannot be exported (continuous ones, Python callables, FMUs, recorders) must be
refused with an FMUExportError that names the block and says why, and every
registered block type must be in one list or the other.

Each FMU is compiled once per module (gcc, about half a second each).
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
from fmpy.validation import validate_fmu

from blocks.engine import Diagram, Simulator
from blocks.engine.block import Block
from blocks.library import block_class, block_types
from fmu.block import FMUBlock
from fmu.errors import FMUExportError
from fmu.export import export_fmu, export_group_fmu, interface

from .native_tools import require_c_compiler

#: The sample period of the cases and the tick of their runs, s.
DT = 0.01
TICKS = 200
#: Outputs of the FMU and of the native block may differ by this much at most.
TOLERANCE = 1e-12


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

VERSIONED = [pytest.param(name, "2.0", id=f"{name}-fmi2") for name in CASES] + [
    pytest.param(name, "3.0", id=f"{name}-fmi3") for name, case in CASES.items() if case.fmi3
]


def base_step_of(block: Block) -> float | None:
    """The base step to export with: None for a sampled block, else the run's tick."""
    return None if block.sample_time is not None else DT


def one_block(block: Block) -> Diagram:
    d = Diagram("b")
    d.add("b", block)
    return d


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """The FMU of a case and FMI version, built the first time it is asked for."""
    require_c_compiler()
    root = tmp_path_factory.mktemp("every_block")
    built: dict[tuple[str, str], object] = {}

    def get(name: str, version: str = "2.0"):
        if (name, version) not in built:
            block = CASES[name].build()
            path = root / f"{name}_{version[0]}.fmu"
            built[(name, version)] = export_fmu(block, "b", path, version, base_step_of(block))
        return built[(name, version)]

    return get


def input_table(case: Case, block: Block, seed: int) -> dict[str, np.ndarray]:
    """One row of random inputs per tick for each input port of ``block``."""
    rng = np.random.default_rng(seed)
    tables = {}
    for port in block.input_ports:
        lo, hi = case.ranges.get(port.name, (-1.0, 1.0))
        tables[port.name] = rng.uniform(lo, hi, (TICKS + 1, port.width))
    return tables


def drive(block: Block, tables: dict[str, np.ndarray], names: list[str]):
    """Results of ``block`` (as ``b``) driven by ``tables``, its outputs ``names`` recorded."""
    d = Diagram("drive")
    d.add("b", block)
    for port, values in tables.items():
        d.add(f"in_{port}", RandomSource(values))
        d.connect(f"in_{port}.y", f"b.{port}")
    d.record(*(f"b.{n}" for n in names))
    return Simulator(d, base_step=DT).run(TICKS * DT)


def compare(case: Case, native_block: Block, fmu_block: FMUBlock, seed: int = 1) -> float:
    """Run both on the same inputs; assert equal outputs; return the largest difference."""
    names = [p.name for p in native_block.output_ports]
    assert [p.name for p in fmu_block.output_ports] == names
    assert [(p.name, p.width) for p in fmu_block.input_ports] == [
        (p.name, p.width) for p in native_block.input_ports
    ]
    tables = input_table(case, native_block, seed)
    native = drive(native_block, tables, names)
    fmu = drive(fmu_block, tables, names)
    worst = 0.0
    for n in names:
        a, b = native[f"b.{n}"], fmu[f"b.{n}"]
        assert a.shape == b.shape == (TICKS + 1, native_block.output_port(n).width), n
        assert np.all(np.isfinite(a)), n
        diff = float(np.max(np.abs(a - b)))
        assert diff <= TOLERANCE, f"output {n}: max |native - fmu| = {diff!r}"
        worst = max(worst, diff)
    spread = max(float(np.max(np.ptp(native[f"b.{n}"], axis=0))) for n in names)
    assert (spread == 0.0) == case.steady, "the run does not exercise the block"
    return worst


def fmu_step(block: Block) -> float:
    """The FMU's communication step: the base step it is exported with."""
    return interface(one_block(block), ["b"], base_step_of(block)).base_step


@pytest.mark.parametrize(("name", "version"), VERSIONED)
def test_the_fmu_is_valid(fmus, name, version):
    assert validate_fmu(str(fmus(name, version))) == []


@pytest.mark.parametrize(("name", "version"), VERSIONED)
def test_the_fmu_block_equals_the_native_block(fmus, name, version):
    case = CASES[name]
    block = case.build()
    fmu = FMUBlock(str(fmus(name, version)), dt=fmu_step(block))
    assert compare(case, block, fmu) <= TOLERANCE


# -- parameters the FMU binds -----------------------------------------------------------------


def flat_start_values(values: dict) -> dict[str, float]:
    """``{"K": [[1, 2]]}`` as the FMU's scalar variables, ``{"K[1,1]": 1.0, "K[1,2]": 2.0}``."""
    flat = {}
    for key, value in values.items():
        array = np.asarray(value, dtype=float)
        if array.ndim == 0:
            flat[key] = float(array)
            continue
        for index in np.ndindex(array.shape):
            flat[f"{key}[{','.join(str(i + 1) for i in index)}]"] = float(array[index])
    return flat


BOUND = {
    "gain_matrix": {"K": [[-0.5, 4.0, 1.25], [2.0, -3.0, 0.75]]},
    "saturation": {"lower": [-0.1, -0.8], "upper": [0.6, 0.05]},
    "pid": {"Kp": 3.5, "Kd": 0.02, "lower": -0.9, "upper": 0.8},
    "integrator_backward_euler_reset": {"initial": -0.15, "upper": 0.25},  # a state and a reset
    "unit_delay": {"initial": [-2.0, 5.0]},
    "adaptive_impedance_controller": {"Kv": 9.0, "Gamma": 1.7, "g": 9.81, "theta0": [1.3, 0.7]},
    "sine": {"amplitude": 0.5, "phase": -1.0, "bias": 0.3},
    "step": {"initial": [1.0, 0.0], "final": [-2.0, 0.5]},
    "constant": {"value": [-4.0, 0.125]},
    "noise": {"mean": [-0.5, 2.0]},
}


@pytest.mark.parametrize(("name", "version"), [p for p in VERSIONED if p.values[0] in BOUND])
def test_a_bound_parameter_set_as_a_start_value_is_the_block_built_with_it(fmus, name, version):
    case, values = CASES[name], BOUND[name]
    flat = flat_start_values(values)
    block = case.build()
    parameters = {
        v.name
        for v in interface(one_block(block), ["b"], base_step_of(block)).variables
        if v.causality == "parameter"
    }
    assert set(flat) <= parameters
    changed = case.build(**values)
    fmu = FMUBlock(str(fmus(name, version)), dt=fmu_step(block), start_values=flat)
    assert compare(case, changed, fmu, seed=3) <= TOLERANCE
    # ... and the new values matter: the run with them is not the default one.
    names = [p.name for p in block.output_ports]
    tables = input_table(case, block, 3)
    default, new = drive(block, tables, names), drive(case.build(**values), tables, names)
    assert any(np.max(np.abs(default[f"b.{n}"] - new[f"b.{n}"])) > 1e-3 for n in names)


def test_a_parameter_the_fmu_does_not_bind_is_not_a_variable(fmus):
    # pid's Ki reaches the program as Ki·dt/2 (a derived value): the FMU keeps the diagram's
    # Ki and has no variable that would pretend to change it.
    block = CASES["pid"].build()
    shown = interface(one_block(block), ["b"])
    assert "derived" in shown.fixed[("b", "Ki")]
    assert "Ki" not in {v.name for v in shown.variables}
    with pytest.raises(Exception, match="no variable 'Ki'"):
        FMUBlock(str(fmus("pid")), dt=DT, start_values={"Ki": 2.0})


# -- a sub-diagram -----------------------------------------------------------------------------


def feedback_loop(values: np.ndarray, K=((0.8, -0.3), (0.2, 0.5))) -> Diagram:
    """in -> sum(+-) -> gain -> unit_delay, the delay fed back to the sum; gain, delay recorded."""
    d = Diagram("loop")
    d.add("in", RandomSource(values))
    d.add("sum", block_class("sum")(signs="+-", width=2))
    d.add("gain", block_class("gain")(K=[list(r) for r in K]))
    d.add("delay", block_class("unit_delay")(width=2, initial=[0.4, -0.6], dt=DT))
    d.connect("in.y", "sum.u1")
    d.connect("sum.y", "gain.u")
    d.connect("gain.y", "delay.u")
    d.connect("delay.y", "sum.u2")
    d.record("gain.y", "delay.y")
    return d


LOOP = ["sum", "gain", "delay"]


@pytest.fixture(scope="module", params=["2.0", "3.0"])
def loop_fmu(request, tmp_path_factory):
    require_c_compiler()
    values = np.random.default_rng(5).uniform(-1.0, 1.0, (TICKS + 1, 2))
    path = tmp_path_factory.mktemp("loop") / f"loop{request.param[0]}.fmu"
    return export_group_fmu(feedback_loop(values), LOOP, path, request.param, "loop_part")


def run_part(part: FMUBlock, values: np.ndarray):
    d = Diagram("outside")
    d.add("in", RandomSource(values))
    d.add("part", part)
    d.connect("in.y", "part.sum_u1")
    d.record("part.gain_y", "part.delay_y")
    return Simulator(d, base_step=DT).run(TICKS * DT)


@pytest.mark.parametrize("K", [None, ((1.1, 0.4), (-0.7, 0.3))], ids=["as_built", "K_set"])
def test_a_sub_diagram_with_feedback_equals_the_sub_diagram_run_natively(loop_fmu, K):
    values = np.random.default_rng(6).uniform(-1.0, 1.0, (TICKS + 1, 2))
    assert validate_fmu(str(loop_fmu)) == []
    shown = interface(feedback_loop(values), LOOP)
    assert [v.name for v in shown.variables if v.causality != "parameter"] == [
        "sum.u1[1]",
        "sum.u1[2]",
        "gain.y[1]",
        "gain.y[2]",
        "delay.y[1]",
        "delay.y[2]",
    ]
    start = {} if K is None else flat_start_values({"gain.K": K})
    native = Simulator(feedback_loop(values, K or ((0.8, -0.3), (0.2, 0.5)))).run(TICKS * DT)
    fmu = run_part(FMUBlock(str(loop_fmu), dt=DT, start_values=start), values)
    for ours, theirs in (("gain.y", "part.gain_y"), ("delay.y", "part.delay_y")):
        assert np.ptp(native[ours]) > 0.1
        assert np.max(np.abs(native[ours] - fmu[theirs])) <= TOLERANCE, ours


# -- what cannot be exported -------------------------------------------------------------------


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


@pytest.mark.parametrize("name", list(REFUSED))
def test_a_block_that_cannot_be_exported_is_refused_naming_it_and_why(name, tmp_path):
    build, why = REFUSED[name]
    target = tmp_path / "x.fmu"
    with pytest.raises(FMUExportError) as error:
        export_fmu(build(), "the_block", target, base_step=DT)
    assert str(error.value).startswith(f"block 'the_block' {why}"), str(error.value)
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_an_fmu_block_is_refused(fmus, tmp_path):
    target = tmp_path / "again.fmu"
    with pytest.raises(FMUExportError) as error:
        export_fmu(FMUBlock(str(fmus("gain_scalar")), dt=DT), "inner", target)
    assert str(error.value).startswith(
        "block 'inner' does not trace (FMUBlock keeps state outside the run"
    ), str(error.value)
    assert not target.exists()


@pytest.mark.parametrize(
    ("other", "why"),
    [(_function, PYTHON.format("FunctionBlock")), (make("derivative"), CONTINUOUS)],
    ids=["function", "derivative"],
)
def test_a_group_with_a_block_that_cannot_be_exported_names_that_block(other, why, tmp_path):
    d = Diagram("mixed")
    d.add("g", block_class("gain")(K=2.0))
    d.add("bad", other())
    d.add("z", block_class("unit_delay")(dt=DT))
    d.connect("g.y", "bad.u")
    d.connect("bad.y", "z.u")
    with pytest.raises(FMUExportError) as error:
        export_group_fmu(d, ["g", "bad", "z"], tmp_path / "mixed.fmu")
    assert str(error.value).startswith(f"block 'bad' {why}"), str(error.value)
    assert error.value.block == "bad"
    assert list(tmp_path.iterdir()) == []


def test_a_stateless_block_without_a_base_step_is_refused(tmp_path):
    with pytest.raises(FMUExportError, match="no block of the diagram has a sample time: give"):
        export_fmu(block_class("gain")(K=2.0), "g", tmp_path / "g.fmu")
    assert list(tmp_path.iterdir()) == []


def test_every_block_type_is_exported_or_refused():
    exported = {CASES[n].build().type_name for n in CASES}
    refused = {REFUSED[n][0]().type_name for n in REFUSED} | {"fmu"}
    assert exported | refused == set(block_types()), "a block type has no case here"
    assert refused - exported == {
        "derivative",
        "transfer_fcn",
        "function",
        "discrete_callable",
        "time_function",
        "fmu",
        "recorder",
    }
