"""math, divide, product's matrix mode, discrete_transfer_fcn, from_file, lookup_1d.

Each block is driven by hand (its ``output``/``update``, no engine) and compared with
an independent reference: numpy's functions (and Python's ``math`` for where a domain
ends), ``numpy.matmul``, ``scipy.signal`` (``tf2ss``, ``dstep``, ``dimpulse``,
``dlsim``), python-control (``control.tf(num, den, dt)``) and ``numpy.interp``. Then a
diagram file with each of them is loaded and run, and one diagram with all of them runs
interpreted, as generated Python and numba-compiled with the same bits (one compile),
and as members equal to its single runs; the math functions also run as one exported
FMU (C), and a domain error stops every engine and the FMU alike.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.signal

from blocks import Block, Diagram, Members, Simulator
from blocks.diagram_file import load_diagram, load_text
from blocks.errors import BlockFailure, ParameterError
from blocks.library import (
    DiscreteTransferFcn,
    Divide,
    FromFile,
    Gain,
    LookupTable,
    MathFunction,
    Mux,
    Product,
    Ramp,
    Sine,
    Step,
    block_class,
)
from blocks.library.lti import LTI, Matrices
from blocks.library.math_function import EXP_LIMIT, FUNCTIONS, HYPERBOLIC_LIMIT, POW10_LIMIT
from tests.library.driving import H, drive, out

RNG = np.random.default_rng(20250611)
ROOT = Path(__file__).resolve().parents[2]
ENGINES = ("interpreted", "python", "compiled")


def ulps(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference of a and b in units of b's last place."""
    return float(np.max(np.abs(a - b) / np.spacing(np.maximum(np.abs(b), 1e-300))))


# -- math ---------------------------------------------------------------------------------------

#: numpy's version of each function: the reference.
NUMPY = {
    "sqrt": np.sqrt,
    "exp": np.exp,
    "log": np.log,
    "log10": np.log10,
    "pow10": lambda u: np.power(10.0, u),
    "square": np.square,
    "reciprocal": np.reciprocal,
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "asin": np.arcsin,
    "acos": np.arccos,
    "atan": np.arctan,
    "sinh": np.sinh,
    "cosh": np.cosh,
    "tanh": np.tanh,
    "abs": np.abs,
    "sign": np.sign,
    "floor": np.floor,
    "ceil": np.ceil,
}
#: Where each function is tried: random inputs in (lo, hi) and the ends of its domain.
RANGES = {
    "sqrt": (0.0, 100.0, [0.0, -0.0, 1e-300, 4.0]),
    "exp": (-50.0, 50.0, [EXP_LIMIT, -745.2, 0.0]),
    "log": (1e-9, 1e9, [1e-300, 1.0, math.e]),
    "log10": (1e-9, 1e9, [1e-300, 1.0, 1000.0]),
    "pow10": (-30.0, 30.0, [POW10_LIMIT, -330.0, 2.0]),
    "square": (-1e5, 1e5, [-0.0, 1e150]),
    "reciprocal": (0.1, 10.0, [-1e-300, 3.0, -0.5]),
    "asin": (-1.0, 1.0, [1.0, -1.0, 0.0]),
    "acos": (-1.0, 1.0, [1.0, -1.0, 0.0]),
    "sinh": (-20.0, 20.0, [HYPERBOLIC_LIMIT, -HYPERBOLIC_LIMIT]),
    "cosh": (-20.0, 20.0, [HYPERBOLIC_LIMIT, -HYPERBOLIC_LIMIT]),
    "sign": (-2.0, 2.0, [0.0, -0.0, 1e-300, -1e-300]),
    "floor": (-10.0, 10.0, [-0.0, -2.0, 2.5, -2.5]),
    "ceil": (-10.0, 10.0, [-0.0, -2.0, 2.5, -2.5]),
}


def test_every_function_has_a_numpy_reference():
    assert set(FUNCTIONS) == set(NUMPY)


#: libm's version of each function (Python's ``math``): what every engine and C compute.
LIBM = {
    **{name: getattr(math, name) for name in ("sqrt", "exp", "log", "log10", "sin", "cos", "tan")},
    **{name: getattr(math, name) for name in ("asin", "acos", "atan", "sinh", "cosh", "tanh")},
    "pow10": lambda u: math.pow(10.0, u),
    "square": lambda u: u * u,
    "reciprocal": lambda u: 1.0 / u,
    "abs": math.fabs,
    "sign": lambda u: float(np.sign(u)),
    "floor": lambda u: float(np.floor(u)),
    "ceil": lambda u: float(np.ceil(u)),
}


@pytest.mark.parametrize("function", list(FUNCTIONS))
def test_math_is_libms_function_and_within_two_ulps_of_numpys(function):
    """Bit-equal to libm; numpy's functions are SIMD code on some CPUs (AVX-512: exp, sin, tan,
    the inverse and hyperbolic functions), within an ulp or two of libm's, so they are the
    independent reference only to that accuracy."""
    lo, hi, edges = RANGES.get(function, (-6.0, 6.0, [0.0, -0.0]))
    u = np.concatenate([RNG.uniform(lo, hi, 300), edges])
    u = np.concatenate([u, np.zeros((-len(u)) % 3)]).reshape(-1, 3)
    y = drive(MathFunction(function, width=3), u)
    libm = np.vectorize(LIBM[function], otypes=[float])(u)
    assert np.array_equal(y.view(np.int64), libm.view(np.int64)), function
    reference = NUMPY[function](u)
    finite = np.isfinite(reference) & (reference != 0.0)
    assert ulps(y[finite], reference[finite]) <= 2.0
    assert np.array_equal(y[~finite], reference[~finite])
    assert np.all(np.isfinite(y))


def test_math_keeps_the_sign_of_zero_where_numpy_does():
    functions = ("sqrt", "abs", "sign", "square", "sin", "tan", "atan", "sinh", "tanh")
    for function in (*functions, "floor", "ceil"):
        u = [-0.0, 0.0, -0.5, 0.5] if function in ("floor", "ceil") else [-0.0, 0.0]
        y = out(MathFunction(function, width=len(u)), u)
        assert np.array_equal(np.signbit(y), np.signbit(NUMPY[function](np.array(u)))), function


#: (function, an input just outside its domain, the error, what the message says of it, the
#: largest/smallest input inside). Python's math module raises at the same inputs.
OUTSIDE = [
    ("sqrt", -1e-300, ValueError, "is negative", -0.0),
    ("log", 0.0, ValueError, "is not positive", 5e-324),
    ("log", -0.0, ValueError, "is not positive", 5e-324),
    ("log10", -2.0, ValueError, "is not positive", 5e-324),
    ("asin", math.nextafter(1.0, 2.0), ValueError, "is outside asin's [-1, 1]", 1.0),
    ("acos", math.nextafter(-1.0, -2.0), ValueError, "is outside acos's [-1, 1]", -1.0),
    ("exp", math.nextafter(EXP_LIMIT, 1e3), OverflowError, "overflows exp", EXP_LIMIT),
    ("pow10", math.nextafter(POW10_LIMIT, 1e3), OverflowError, "overflows 10^u", POW10_LIMIT),
    ("sinh", -math.nextafter(HYPERBOLIC_LIMIT, 1e3), OverflowError, "overflows sinh", -710.0),
    ("cosh", math.nextafter(HYPERBOLIC_LIMIT, 1e3), OverflowError, "overflows cosh", 710.0),
    ("reciprocal", -0.0, ZeroDivisionError, "is 0", 1e-300),
]
PYTHON_MATH = {
    "sqrt": math.sqrt,
    "log": math.log,
    "log10": math.log10,
    "asin": math.asin,
    "acos": math.acos,
    "exp": math.exp,
    "pow10": lambda u: 10.0**u,
    "sinh": math.sinh,
    "cosh": math.cosh,
    "reciprocal": lambda u: 1.0 / u,
}


@pytest.mark.parametrize(("function", "bad", "error", "says", "inside"), OUTSIDE)
def test_an_input_outside_the_domain_is_refused_naming_the_input(
    function, bad, error, says, inside
):
    with pytest.raises(error):  # where Python's math draws the line
        PYTHON_MATH[function](bad)
    assert math.isfinite(PYTHON_MATH[function](inside))
    block = MathFunction(function, width=2)
    with pytest.raises(error) as info:
        out(block, [inside, bad])
    assert str(info.value).startswith(f"math: {function} of input u[1] = {bad!r}, which {says}")
    assert block.fault_description.startswith(f"an input of {function} {says}")
    members = out(block, [np.array([inside, inside]), np.array([inside, inside])])
    assert np.all(np.isfinite(members))
    with pytest.raises(error, match=rf"u\[0\] = {re.escape(repr(bad))} in member 2"):
        out(block, [np.array([inside, inside, bad]), np.array([inside] * 3)])


def test_math_refuses_an_unknown_function_listing_the_known_ones():
    with pytest.raises(ParameterError, match="math: function must be one of sqrt, exp, log"):
        MathFunction("cbrt")
    with pytest.raises(ParameterError, match="math: width must be a positive integer"):
        MathFunction("sin", width=0)


def fault_diagram(function: str = "sqrt", start: float = 0.5) -> Diagram:
    """A ramp falling from ``start`` at 1/s into ``function``: it leaves sqrt's domain at 0.5 s."""
    d = Diagram("fault")
    d.add("r", Ramp(slope=-1.0, initial=start))
    d.add("m", MathFunction(function))
    d.connect("r.y", "m.u")
    d.record("m.y")
    return d


def test_a_domain_error_stops_every_engine_at_the_same_tick_naming_block_and_input():
    for engine in ENGINES:
        with pytest.raises(BlockFailure) as info:
            Simulator(fault_diagram(), base_step=H, engine=engine).run(1.0)
        message = str(info.value)
        assert "block 'm' failed in output(): ValueError: math: sqrt of input u[0] = " in message
        assert "which is negative (sqrt needs u >= 0)" in message, engine
        assert round(info.value.time / H) == 51, engine  # 0.5 − 0.51 < 0 first at tick 51
        assert len(info.value.results["m.y"]) == 51, engine


@pytest.mark.parametrize(
    ("function", "start", "error"),
    [("log", 0.3, "ValueError"), ("asin", 1.3, "ValueError"), ("reciprocal", 0.25, "ZeroDivision")],
)
def test_other_domain_errors_stop_the_traced_python_as_the_interpreted_run(function, start, error):
    ticks = {}
    for engine in ("interpreted", "python"):
        with pytest.raises(BlockFailure, match=f"{error}.*math: {function} of input u") as info:
            Simulator(fault_diagram(function, start), base_step=0.05, engine=engine).run(2.0)
        ticks[engine] = round(info.value.time / 0.05)
    assert ticks["interpreted"] == ticks["python"]


#: Each function's input: x (within ±1.3), e^x (positive) or x/2 (within asin's domain).
POSITIVE = ("sqrt", "log", "log10", "reciprocal")
WITHIN_ONE = ("asin", "acos")


# -- math as C: every function in an exported FMU --------------------------------------------


class Samples(Block):
    """A new random value every hit: row round(t/dt) of ``values`` (the same in every run)."""

    traceable = False

    def __init__(self, values: np.ndarray, dt: float = H) -> None:
        self.values = np.asarray(values, dtype=float)
        self.dt = dt
        super().__init__(outputs={"y": self.values.shape[1]}, feedthrough=False, sample_time=dt)

    def output(self, t, state, inputs):
        return (tuple(float(v) for v in self.values[round(t / self.dt)]),)


def math_group(values: np.ndarray, part=None) -> Diagram:
    """``values`` into every math function (as ``every_block`` feeds them), or into ``part``."""
    d = Diagram("math")
    d.add("in", Samples(values))
    if part is not None:
        d.add("part", part)
        d.connect("in.y", "part.x_u")
        d.record(*(f"part.m_{f}_y" for f in FUNCTIONS))
        return d
    d.add("x", Gain(1.0, width=2))
    d.add("half", Gain(0.5, width=2))
    d.connect("in.y", "x.u")
    d.connect("x.y", "half.u")
    for function in FUNCTIONS:
        d.add(f"m_{function}", MathFunction(function, width=2))
    for function in FUNCTIONS:
        source = (
            "half.y" if function in WITHIN_ONE else "m_exp.y" if function in POSITIVE else "x.y"
        )
        d.connect(source, f"m_{function}.u")
    d.record(*(f"m_{f}.y" for f in FUNCTIONS))
    return d


def test_every_math_function_runs_as_c_and_a_domain_error_stops_the_fmu(tmp_path):
    from fmu.block import FMUBlock
    from fmu.export import export_fmu, export_group_fmu
    from tests.fmu.native_tools import require_c_compiler

    require_c_compiler()
    values = RNG.uniform(-1.9, 1.9, (201, 2))
    names = ["x", "half", *(f"m_{f}" for f in FUNCTIONS)]
    path = export_group_fmu(math_group(values), names, tmp_path / "math.fmu", "2.0", "math")
    native = Simulator(math_group(values), base_step=H).run(2.0)
    fmu = Simulator(math_group(values, FMUBlock(str(path), dt=H)), base_step=H).run(2.0)
    for f in FUNCTIONS:
        assert np.array_equal(native[f"m_{f}.y"], fmu[f"part.m_{f}_y"]), f
    # The guard of the C program stops the FMU where the engines stop.
    sqrt = export_fmu(MathFunction("sqrt"), "m", tmp_path / "sqrt.fmu", "2.0", H)
    d = Diagram("c")
    d.add("r", Ramp(slope=-1.0, initial=0.5))
    d.add("m", FMUBlock(str(sqrt), dt=H))
    d.connect("r.y", "m.u")
    d.record("m.y")
    with pytest.raises(BlockFailure) as info:
        Simulator(d, base_step=H).run(1.0)
    assert "at t = 0.51 s: block 'm' in output(): an input of sqrt is negative" in str(info.value)


# -- divide and product's matrix mode -----------------------------------------------------------


def test_divide_is_numpys_quotient_and_names_a_zero_divisor():
    a, b = RNG.uniform(-3.0, 3.0, (2, 60, 2))
    assert np.array_equal(drive(Divide(width=2), a, b), a / b)
    assert Divide().parameters() == {"width": 1}
    assert block_class("divide") is Divide and Divide.type_name == "divide"
    assert Product.type_name == "product"
    with pytest.raises(ZeroDivisionError, match=r"divide: input u2\[1\] is 0 and divides"):
        out(Divide(width=2), [1.0, 2.0], [1.0, 0.0])
    assert out(Divide(), [3.0], [1.5]).tolist() == [2.0]


@pytest.mark.parametrize(
    "shapes",
    [[(2, 3), (3, 2)], [(1, 4), (4, 1)], [(3, 3), (3, 3), (3, 1)], [(4, 2), (2, 5)], [(1, 1)]],
    ids=["2x3.3x2", "dot", "chain", "4x2.2x5", "one"],
)
def test_the_matrix_product_is_numpys_matmul(shapes):
    block = Product("*" * len(shapes), multiplication="matrix", shapes=[list(s) for s in shapes])
    assert [p.width for p in block.input_ports] == [r * c for r, c in shapes]
    assert block.output_port("y").width == shapes[0][0] * shapes[-1][1]
    worst = 0.0
    for _ in range(40):
        matrices = [RNG.normal(size=s) for s in shapes]
        y = out(block, *[m.ravel().tolist() for m in matrices])
        reference = matrices[0]
        for m in matrices[1:]:
            reference = np.matmul(reference, m)
        worst = max(worst, float(np.max(np.abs(y - reference.ravel()))))
        assert np.allclose(y, reference.ravel(), rtol=1e-14, atol=1e-14)
    assert worst <= 1e-14


def test_the_matrix_product_is_exact_on_integers_and_row_major():
    block = Product(multiplication="matrix", shapes=[[2, 3], [3, 2]])
    a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]  # [[1, 2, 3], [4, 5, 6]]
    b = [7.0, 8.0, 9.0, 10.0, 11.0, 12.0]  # [[7, 8], [9, 10], [11, 12]]
    assert out(block, a, b).tolist() == [58.0, 64.0, 139.0, 154.0]


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"multiplication": "dot"}, "multiplication must be element or matrix"),
        ({"multiplication": "matrix"}, "multiplication: matrix needs shapes"),
        (
            {"multiplication": "matrix", "ops": "*/", "shapes": [[1, 1], [1, 1]]},
            "a matrix product multiplies",
        ),
        ({"multiplication": "matrix", "shapes": [[2, 3], [2, 3]]}, "u1 is 2x3 and u2 is 2x3"),
        ({"multiplication": "matrix", "shapes": [[2, 3]]}, "shapes must be one \\[rows, cols\\]"),
        ({"multiplication": "matrix", "shapes": [[2, 0], [0, 1]]}, "shapes must be one \\["),
        (
            {"multiplication": "matrix", "shapes": [[1, 1], [1, 1]], "width": 2},
            "a matrix product takes shapes",
        ),
        ({"shapes": [[1, 1], [1, 1]]}, "shapes are for multiplication: matrix"),
    ],
)
def test_product_refuses_bad_matrix_parameters(parameters, message):
    with pytest.raises(ParameterError, match=f"product: {message}"):
        Product(**parameters)


# -- discrete_transfer_fcn ----------------------------------------------------------------------

FUNCTIONS_IN_Z = [
    ([0.2], [1.0, -0.8]),  # first-order lag, DC gain 1
    ([1.0, 0.5], [1.0, -0.3, 0.1]),  # strictly proper, second order
    ([0.5, -0.2, 0.1], [1.0, -1.1, 0.4]),  # biproper: y depends directly on u
    ([0.3, 0.0, -0.1], [2.0, -1.0, 0.5, -0.1]),  # den not monic, third order
    ([0.0, 0.0, 1.0], [1.0, 0.0]),  # leading zeros of num: a unit delay
]
N = 60


@pytest.mark.parametrize(("num", "den"), FUNCTIONS_IN_Z)
def test_the_realization_is_scipys_tf2ss(num, den):
    block = DiscreteTransferFcn(num, den, dt=0.1)
    trimmed = np.trim_zeros(np.asarray(num), "f")  # scipy warns of leading zeros
    for ours, theirs in zip(block.matrices, scipy.signal.tf2ss(trimmed, den), strict=True):
        assert np.array_equal(ours, theirs)
    assert block.has_direct_feedthrough == (np.trim_zeros(np.asarray(num), "f").size == len(den))


@pytest.mark.parametrize(("num", "den"), FUNCTIONS_IN_Z)
def test_step_impulse_and_any_input_are_scipys_and_python_controls(num, den):
    dt = 0.1
    block = DiscreteTransferFcn(num, den, dt=dt)
    system = (np.trim_zeros(np.asarray(num), "f"), den, dt)
    (step,) = scipy.signal.dstep(system, n=N)[1]
    (impulse,) = scipy.signal.dimpulse(system, n=N)[1]
    u = RNG.normal(size=N)
    forced = scipy.signal.dlsim(system, u)[1][:, 0]
    assert np.allclose(drive(block, np.ones(N))[:, 0], step[:, 0], rtol=1e-12, atol=1e-12)
    assert np.allclose(drive(block, np.eye(N)[0])[:, 0], impulse[:, 0], rtol=1e-12, atol=1e-12)
    y = drive(block, u)[:, 0]
    assert np.allclose(y, forced, rtol=1e-12, atol=1e-12)
    T = np.arange(N) * dt
    tf = control.tf(num, den, dt)
    assert np.allclose(y, control.forced_response(tf, T, u).outputs, rtol=1e-10, atol=1e-12)
    assert np.allclose(
        drive(block, np.ones(N))[:, 0], control.step_response(tf, T).outputs, atol=1e-12
    )
    # What python-control sees of the block is the function and the realization that runs.
    assert block.system.dt == dt and control.isdtime(block.system, strict=True)
    assert np.allclose(block.system.num[0][0], np.trim_zeros(np.asarray(num), "f") / 1.0)
    assert block.discrete_system.dt == dt and block.continuous_system is None
    for z in np.exp(1j * dt * np.array([0.3, 2.0, 20.0])):
        assert np.isclose(control.evalfr(block.discrete_system, z), control.evalfr(tf, z))
    ss = block.discrete_system  # the very matrices that run, not python-control's realization
    for ours, theirs in zip(block.matrices, (ss.A, ss.B, ss.C, ss.D), strict=True):
        assert np.array_equal(ours, theirs)


def test_sampled_matrices_run_as_given_and_are_not_integrated():
    A, B, C, D = np.array([[0.5]]), np.array([[1.0]]), np.array([[2.0]]), np.array([[0.0]])
    block = LTI(Matrices(A, B, C, D, sampled=True), dt=0.1)
    assert [m.tolist() for m in block.matrices] == [[[0.5]], [[1.0]], [[2.0]], [[0.0]]]
    assert drive(block, np.ones(4))[:, 0].tolist() == [0.0, 2.0, 3.0, 3.5]
    assert block.continuous_system is None and block.system.dt == 0.1
    with pytest.raises(ParameterError, match="the system is discrete; give dt"):
        LTI(Matrices(A, B, C, D, sampled=True), method="continuous")


def test_the_initial_state_is_dlsims():
    num, den = [0.5, 0.1], [1.0, -1.2, 0.5]
    u = RNG.normal(size=N)
    y = drive(DiscreteTransferFcn(num, den, dt=0.1, x0=[0.3, -0.2]), u)[:, 0]
    A, B, C, D = scipy.signal.tf2ss(num, den)
    reference = scipy.signal.dlsim((A, B, C, D, 0.1), u, x0=[0.3, -0.2])[1][:, 0]
    assert np.allclose(y, reference, rtol=1e-12, atol=1e-12)


def test_the_discrete_transfer_fcn_example_of_the_docstring():
    y = drive(DiscreteTransferFcn([0.2], [1, -0.8], dt=0.1), np.ones(4))[:, 0]
    assert np.allclose(y, [0.0, 0.2, 0.36, 0.488], atol=1e-15)


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"num": [1.0, 0.0, 0.0], "den": [1.0, 0.5]}, "num has degree 2 above den's 1"),
        ({"den": [0.0, 1.0]}, "the leading coefficient of den must be non-zero"),
        ({"num": [0.0, 0.0]}, "num is all zeros"),
        ({"num": ["a"]}, "num must be a list of numbers"),
        ({"den": [1.0, math.nan]}, "den must be a non-empty list of finite numbers"),
        ({"dt": 0.0}, "dt must be a positive, finite period"),
        ({"x0": [1.0, 2.0]}, "x0 has 2 entries, the realization has 1 states"),
    ],
)
def test_discrete_transfer_fcn_refuses_bad_parameters(parameters, message):
    with pytest.raises(ParameterError, match=f"discrete_transfer_fcn: {message}"):
        DiscreteTransferFcn(**parameters)


def test_step_feeds_the_discrete_transfer_fcn_as_dstep_in_a_run():
    d = Diagram("step")
    d.add("u", Step(step_time=0.0, initial=0.0, final=1.0))
    d.add("z", DiscreteTransferFcn([1.0, 0.5], [1.0, -0.3, 0.1], dt=0.05))
    d.connect("u.y", "z.u")
    d.record("z.y")
    res = Simulator(d, base_step=0.05).run(1.0)
    (step,) = scipy.signal.dstep(([1.0, 0.5], [1.0, -0.3, 0.1], 0.05), n=len(res.t))[1]
    assert np.allclose(res["z.y"][:, 0], step[:, 0], atol=1e-13)


# -- from_file ----------------------------------------------------------------------------------


def write_csv(path: Path, header: list[str] | None, rows: np.ndarray) -> Path:
    lines = [",".join(header)] if header else []
    lines += [",".join(repr(float(x)) for x in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def sample_table(n: int = 40):
    times = np.cumsum(RNG.uniform(0.01, 0.2, n)) - 0.3  # irregular, starting below 0
    return times, RNG.normal(size=(n, 2))


def zero_order(times, values, q):
    """The last sample at or before each q (the first before the table): a textbook hold."""
    k = np.clip(np.searchsorted(times, q, side="right") - 1, 0, len(times) - 1)
    return values[k]


def query_times(times):
    inside = RNG.uniform(times[0], times[-1], 400)
    return np.sort(np.concatenate([inside, times, [times[0] - 1.0, times[-1] + 0.5]]))


@pytest.mark.parametrize("extrapolation", ["hold", "zero"])
def test_from_file_is_numpys_interp(tmp_path, extrapolation):
    times, values = sample_table()
    # The time column is named t and is not the first one; the other columns are signals.
    rows = np.column_stack([values[:, 0], times, values[:, 1]])
    path = write_csv(tmp_path / "data.csv", ["a", "t", "b"], rows)
    block = FromFile(str(path), extrapolation=extrapolation)
    assert block.names == ["a", "b"] and block.output_port("y").width == 2
    q = query_times(times)
    y = drive(block, times=q)
    edge = 0.0 if extrapolation == "zero" else None
    for j in range(2):
        reference = np.interp(q, times, values[:, j], left=edge, right=edge)
        assert np.array_equal(y[:, j], reference), np.max(np.abs(y[:, j] - reference))
    assert np.array_equal(drive(block, times=times), values)  # exact at the samples


@pytest.mark.parametrize("extrapolation", ["hold", "zero"])
def test_from_file_hold_is_a_zero_order_hold(tmp_path, extrapolation):
    times, values = sample_table()
    path = write_csv(tmp_path / "data.csv", ["t", "a", "b"], np.column_stack([times, values]))
    block = FromFile(str(path), interpolation="hold", extrapolation=extrapolation)
    q = query_times(times)
    reference = zero_order(times, values, q)
    if extrapolation == "zero":
        reference[(q < times[0]) | (q > times[-1])] = 0.0
    assert np.array_equal(drive(block, times=q), reference)


def test_from_file_reads_npz_arrays_and_picks_columns(tmp_path):
    times, values = sample_table(30)
    matrix = RNG.normal(size=(30, 3))
    path = tmp_path / "log.npz"
    np.savez(path, speed=values[:, 0], t=times, forces=matrix)
    block = FromFile(str(path))
    assert block.names == ["speed", "forces[0]", "forces[1]", "forces[2]"]
    q = query_times(times)
    y = drive(block, times=q)
    table = np.column_stack([values[:, 0], matrix])
    for j in range(4):
        assert np.array_equal(y[:, j], np.interp(q, times, table[:, j]))
    picked = FromFile(str(path), columns=["forces"], interpolation="hold")
    assert np.array_equal(drive(picked, times=q), zero_order(times, matrix, q))
    np.savez(tmp_path / "other.npz", time_s=times, x=values[:, 1])
    renamed = FromFile(str(tmp_path / "other.npz"), time="time_s")
    assert np.array_equal(drive(renamed, times=q)[:, 0], np.interp(q, times, values[:, 1]))


def test_from_file_csv_without_header_or_without_t_takes_the_first_column(tmp_path):
    times, values = sample_table(20)
    q = query_times(times)
    bare = write_csv(tmp_path / "bare.csv", None, np.column_stack([times, values]))
    block = FromFile(str(bare))
    assert block.names == ["column 2", "column 3"]
    assert np.array_equal(drive(block, times=q)[:, 1], np.interp(q, times, values[:, 1]))
    named = write_csv(tmp_path / "named.csv", ["time", "x", "y"], np.column_stack([times, values]))
    block = FromFile(str(named), columns=["y"])
    assert np.array_equal(drive(block, times=q)[:, 0], np.interp(q, times, values[:, 1]))
    assert np.array_equal(
        drive(FromFile(str(named), time="time", columns=["x"]), times=q)[:, 0],
        np.interp(q, times, values[:, 0]),
    )
    commented = tmp_path / "commented.csv"
    commented.write_text("\ufeff# a log\n\n t , v \n0, 1\n# a pause\n2,3\n\n")
    assert drive(FromFile(str(commented)), times=[1.0])[0].tolist() == [2.0]


def test_from_file_example_of_the_docstring(tmp_path):
    path = tmp_path / "drive.csv"
    path.write_text("t,torque\n0,0\n1,2\n3,2\n")
    assert drive(FromFile(str(path)), times=[0.5, 1.0, 2.0, 5.0])[:, 0].tolist() == [1, 2, 2, 2]
    held = FromFile(str(path), interpolation="hold")
    assert drive(held, times=[0.5, 1.0, 5.0])[:, 0].tolist() == [0, 2, 2]


def test_from_file_error_extrapolation_stops_the_run_outside_the_table(tmp_path):
    path = write_csv(tmp_path / "short.csv", ["t", "x"], np.array([[0.0, 1.0], [0.5, 2.0]]))
    for engine in ("interpreted", "python"):
        d = Diagram("short")
        d.add("f", FromFile(str(path), extrapolation="error"))
        d.record("f.y")
        with pytest.raises(BlockFailure, match=r"from_file: t = 0\.51 s is outside the time range"):
            Simulator(d, base_step=H, engine=engine).run(1.0)
    block = FromFile(str(path), extrapolation="error")
    assert block.fault_description == "t is outside the time range [0.0, 0.5] s of short.csv"
    assert out(block, t=0.5).tolist() == [2.0]


def bad_table(tmp_path: Path, name: str, text: str | None = None, **arrays) -> str:
    path = tmp_path / name
    if text is not None:
        path.write_text(text)
    elif arrays:
        np.savez(path, **arrays)
    return str(path)


@pytest.mark.parametrize(
    ("name", "text", "arrays", "parameters", "message"),
    [
        ("d.csv", "t,x\n0,1\n1,2\n1,3\n", {}, {}, r"d.csv: the times must be strictly increasing"),
        ("d.csv", "t,x\n0,1\n2,2\n1,3\n", {}, {}, r"but sample 2 \(t = 1.0 s\) follows t = 2.0"),
        ("d.csv", "t,x\n0,1\n1,nan\n", {}, {}, r"d.csv: 'x' is nan at t = 1.0 s \(sample 1\)"),
        ("d.csv", "t,x\n0,1\ninf,2\n", {}, {}, r"the time of sample 1 is inf, not finite"),
        ("d.csv", "t,x\n0,1\n1,2\n", {}, {"columns": ["y"]}, r"d.csv has no column 'y' \(its"),
        ("d.csv", "t,x\n0,1\n1,2\n", {}, {"time": "s"}, r"d.csv has no column 's' \(its co"),
        ("d.csv", "t,x\n0,1\n1,2\n", {}, {"columns": ["t"]}, r"column 't' is the time, not a s"),
        ("d.csv", "t,x\n0,1\n", {}, {}, r"d.csv has 1 samples; a file may have 2 to 10,000,000"),
        ("d.csv", "t,x\n0,1\n1,oops\n", {}, {}, r"d.csv: could not convert string 'oops'"),
        ("d.csv", "t,x\n0,1,2\n1,2,3\n", {}, {}, r"the rows have 3 columns, the first row 2"),
        ("d.csv", "t,x\n", {}, {}, r"d.csv has no rows of samples"),
        ("d.csv", "t\n0\n1\n", {}, {}, r"d.csv has no signal column besides the time"),
        ("d.csv", "t,x,x\n0,1,2\n1,2,3\n", {}, {}, r"the header names 'x' twice"),
        ("d.csv", "0,1\n1,2\n", {}, {"columns": ["x"]}, r"d.csv has no header row"),
        ("d.txt", "0,1\n1,2\n", {}, {}, r"d.txt is not a .csv or .npz file"),
        ("gone.csv", None, {}, {}, r"no such file '.*gone.csv'"),
        ("d.npz", None, {"x": [1.0, 2.0]}, {}, r"d.npz has no array 't' \(its arrays: x\)"),
        ("d.npz", None, {"t": [0.0, 1.0], "x": [1.0]}, {}, r"'x' must have one value or one row"),
        ("d.npz", None, {"t": [0.0, 1.0]}, {}, r"d.npz has no signal array besides 't'"),
        ("d.npz", "not a zip", {}, {}, r"d.npz is not an .npz archive"),
        ("d.npz", None, {"t": [0, 1], "x": [1, 2]}, {"columns": ["v"]}, r"has no array 'v'"),
    ],
)
def test_from_file_refuses_a_bad_table_naming_the_file(
    tmp_path, name, text, arrays, parameters, message
):
    path = bad_table(tmp_path, name, text, **arrays)
    with pytest.raises(ParameterError, match=f"from_file: .*{message}"):
        FromFile(path, **parameters)


def test_from_file_refuses_more_samples_than_a_table_takes(tmp_path, monkeypatch):
    monkeypatch.setattr("blocks.library.from_file.MAX_BREAKPOINTS", 256)
    t = np.arange(257) * 0.01
    path = write_csv(tmp_path / "long.csv", ["t", "x"], np.column_stack([t, np.sin(t)]))
    with pytest.raises(ParameterError, match="long.csv has 257 samples; a file may have 2 to 256:"):
        FromFile(str(path))
    assert FromFile(str(write_csv(tmp_path / "ok.csv", ["t", "x"], np.column_stack([t, t])[:256])))


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"interpolation": "cubic"}, "interpolation must be linear or hold"),
        ({"extrapolation": "linear"}, "extrapolation must be hold, error or zero"),
        ({"columns": "x"}, "columns must be a list of names"),
        ({"time": 3}, "time must be a column name"),
        ({"file": 12}, "file must be the path of a .csv or .npz file, got 12"),
    ],
)
def test_from_file_refuses_bad_options(tmp_path, parameters, message):
    path = write_csv(tmp_path / "d.csv", ["t", "x"], np.array([[0.0, 1.0], [1.0, 2.0]]))
    with pytest.raises(ParameterError, match=f"from_file: {message}"):
        FromFile(**{"file": str(path), **parameters})


def test_a_diagram_file_names_its_data_file_relative_to_itself(tmp_path, monkeypatch):
    folder = tmp_path / "project"
    (folder / "data").mkdir(parents=True)
    write_csv(folder / "data" / "drive.csv", ["t", "x"], np.array([[0.0, 0.0], [1.0, 4.0]]))
    (folder / "play.yaml").write_text(
        """\
base_step: 0.25
duration: 1.5
blocks:
  f: {type: from_file, file: data/drive.csv, extrapolation: zero}
connections: []
record: [f.y]
"""
    )
    monkeypatch.chdir(tmp_path)  # not the diagram's folder
    loaded = load_diagram("project/play.yaml")
    block = loaded.diagram.blocks["f"]
    assert Path(block.file).resolve() == folder / "data" / "drive.csv"
    res = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    assert res["f.y"][:, 0].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 0.0, 0.0]
    with pytest.raises(Exception, match=r"from_file: no such file '.*missing.csv'"):
        load_text(
            "base_step: 0.1\nduration: 1\nblocks:\n  f: {type: from_file, file: missing.csv}\n"
            "connections: []\nrecord: [f.y]\n",
            "x.yaml",
            folder=folder,
        )


# -- lookup_1d ----------------------------------------------------------------------------------


def test_lookup_1d_is_the_lookup_table_under_the_name_that_pairs_with_lookup_2d():
    from blocks.diagram_file.build_blocks import ALIASES

    for name in ("lookup1d", "1d_lookup", "1d_lookup_table", "1-D_Lookup_Table"):
        assert ALIASES[name.casefold().replace("-", "_")] == "lookup_1d", name
    text = (
        "base_step: 0.1\nduration: 0.2\nblocks:\n  c: {type: constant, value: 0.5}\n"
        "  l: {type: lookup_1d, breakpoints: [0, 1], values: [0, 10]}\n"
        "connections: [c.y -> l.u]\nrecord: [l.y]\n"
    )
    loaded = load_text(text, "alias.yaml")
    block = loaded.diagram.blocks["l"]
    assert isinstance(block, LookupTable) and block.type_name == "lookup_1d"
    assert Simulator(loaded.diagram, base_step=0.1).run(0.2)["l.y"][-1, 0] == 5.0
    with pytest.raises(Exception, match="the block type that does it is 'lookup_1d'"):
        load_text(text.replace("lookup_1d", "1d_lookup"), "alias.yaml")


# -- a diagram file with each new block ---------------------------------------------------------


def test_a_diagram_file_with_the_new_types(tmp_path):
    times = np.linspace(0.0, 1.0, 11)
    write_csv(tmp_path / "u.csv", ["t", "a", "b"], np.column_stack([times, times, 1.0 + times]))
    (tmp_path / "new.yaml").write_text(
        """\
base_step: 0.1
duration: 1
blocks:
  f: {type: from_file, file: u.csv}
  split: {type: demux, widths: [1, 1]}
  root: {type: math, function: sqrt}
  q: {type: divide}
  outer: {type: product, multiplication: matrix, shapes: [[2, 1], [1, 2]]}
  lag: {type: discrete_transfer_fcn, num: [0.2], den: [1, -0.8], dt: 0.1}
connections:
  - f.y -> split.u
  - split.y1 -> root.u
  - split.y1 -> q.u1
  - split.y2 -> q.u2
  - f.y -> outer.u1
  - f.y -> outer.u2
  - q.y -> lag.u
record: [root.y, q.y, outer.y, lag.y]
"""
    )
    loaded = load_diagram(tmp_path / "new.yaml")
    res = Simulator(loaded.diagram, base_step=loaded.base_step).run(loaded.duration)
    t = res.t
    assert np.allclose(res["root.y"][:, 0], np.sqrt(t), atol=1e-15)
    assert np.allclose(res["q.y"][:, 0], t / (1.0 + t), atol=1e-15)
    ab = np.stack([t, 1.0 + t], axis=1)
    assert np.allclose(res["outer.y"], np.einsum("ki,kj->kij", ab, ab).reshape(-1, 4))
    (lag,) = scipy.signal.dlsim(([0.2], [1.0, -0.8], 0.1), t / (1.0 + t))[1].T
    assert np.allclose(res["lag.y"][:, 0], lag, atol=1e-14)
    assert isinstance(loaded.diagram.blocks["q"], Divide)
    assert isinstance(loaded.diagram.blocks["lag"], DiscreteTransferFcn)


def test_checking_and_listing_import_neither_python_control_nor_scipy_signal(tmp_path):
    (tmp_path / "drive.csv").write_text("t,a\n0,0\n1,1\n")
    diagram = tmp_path / "lazy.yaml"
    diagram.write_text(
        """\
base_step: 0.1
duration: 1
blocks:
  f: {type: from_file, file: drive.csv}
  m: {type: math, function: exp}
  z: {type: discrete_transfer_fcn, num: [0.2], den: [1, -0.8], dt: 0.1}
connections: [f.y -> m.u, m.y -> z.u]
record: [z.y]
"""
    )
    heavy = ("control", "scipy.signal", "scipy.integrate", "matplotlib.pyplot", "numba")
    probe = (
        "import json, sys\nfrom blocks.cli.main import main\n"
        "code = main(sys.argv[1:])\n"
        f"print(json.dumps([code, [m for m in {heavy!r} if m in sys.modules]]))"
    )
    for argv in (["check", str(diagram)], ["list", "discrete_transfer_fcn", "math"]):
        done = subprocess.run(
            [sys.executable, "-c", probe, *argv],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=120,
            check=False,
        )
        assert json.loads(done.stdout.strip().splitlines()[-1]) == [0, []], done.stderr


# -- every engine -------------------------------------------------------------------------------


def every_block(folder: Path, amplitude=0.8) -> Diagram:
    """Every new block in one diagram, fed by sines and each other."""
    d = Diagram("more blocks")
    d.add("s1", Sine(1.0, 1.3, 0.2, 0.1))
    d.add("s2", Sine(0.9, 0.45, 1.0, -0.2))
    d.add("pair", Mux([1, 1]))
    d.add("scale", Gain(amplitude, width=2))
    d.add("x", Gain([[1.0, 0.4]]))  # the two sines mixed
    d.add("half", Gain(0.5))
    d.connect("s1.y", "pair.u1")
    d.connect("s2.y", "pair.u2")
    d.connect("pair.y", "scale.u")
    d.connect("scale.y", "x.u")
    d.connect("x.y", "half.u")
    for function in FUNCTIONS:
        d.add(f"m_{function}", MathFunction(function))
    for function in FUNCTIONS:
        source = (
            "half.y" if function in WITHIN_ONE else "m_exp.y" if function in POSITIVE else "x.y"
        )
        d.connect(source, f"m_{function}.u")
    d.add("ratio", Divide())
    d.connect("m_sin.y", "ratio.u1")
    d.connect("m_exp.y", "ratio.u2")
    d.add("matrix", Product("**", multiplication="matrix", shapes=[[2, 1], [1, 3]]))
    d.add("six", Mux([1, 1, 1]))
    for k, name in enumerate(("m_cos", "m_atan", "m_tanh")):
        d.connect(f"{name}.y", f"six.u{k + 1}")
    d.connect("pair.y", "matrix.u1")
    d.connect("six.y", "matrix.u2")
    d.add("lag", DiscreteTransferFcn([0.5, -0.2, 0.1], [1.0, -1.1, 0.4], dt=0.02))
    d.add("delay", DiscreteTransferFcn([0.3], [1.0, -0.5, 0.06], dt=0.01, x0=[0.2, -0.1]))
    d.connect("s1.y", "lag.u")
    d.connect("lag.y", "delay.u")
    times = np.linspace(-0.1, 1.5, 9)
    table = np.column_stack([times, np.cos(3 * times), times**2])
    path = write_csv(folder / "drive.csv", ["t", "c", "p"], table)
    d.add("file", FromFile(str(path)))
    d.add("file_hold", FromFile(str(path), interpolation="hold", extrapolation="zero"))
    d.record(*(f"m_{f}.y" for f in FUNCTIONS))
    d.record("ratio.y", "matrix.y", "lag.y", "delay.y", "file.y", "file_hold.y")
    return d


def test_every_engine_gives_the_same_bits(tmp_path):
    results = {e: Simulator(every_block(tmp_path), base_step=H, engine=e).run(2.0) for e in ENGINES}
    ref = results["interpreted"]
    assert results["compiled"].metadata["engine"] == "compiled"
    for engine, res in results.items():
        assert res.signals.keys() == ref.signals.keys()
        for name in ref.signals:  # the same bits: signs of zero count, as NaNs' payloads
            assert np.array_equal(res[name].view(np.int64), ref[name].view(np.int64)), (
                engine,
                name,
            )
    for name in ref.signals:  # every block acts
        assert np.ptp(ref[name]) > 0.05 or name == "m_floor.y", name
    assert set(np.unique(ref["m_sign.y"])) == {-1.0, 1.0}
    assert np.ptp(ref["m_floor.y"]) >= 2.0  # x crosses 0 and -1
    t = ref.t
    samples = np.linspace(-0.1, 1.5, 9)
    assert np.array_equal(ref["file.y"][:, 1], np.interp(t, samples, samples**2))
    assert np.all(ref["file_hold.y"][t > 1.5] == 0.0)


def test_a_members_run_equals_the_single_runs(tmp_path):
    """Compiled, member i is its single run bit for bit (libm in both); interpreted, the members
    take numpy's functions, which are SIMD code on some CPUs (AVX-512) and within a few ulps of
    libm's there, so the members agree with their single runs to that accuracy."""
    amplitudes = [0.3, 0.8, 1.1]
    runs = {
        engine: Simulator(every_block(tmp_path, Members(amplitudes)), base_step=H, engine=engine)
        for engine in ("compiled", "interpreted")
    }
    compiled, numpy_members = (simulator.run(1.0) for simulator in runs.values())
    assert compiled.metadata["engine"] == "compiled" and compiled.members == 3
    assert numpy_members.metadata["engine"] == "interpreted" and numpy_members.members == 3
    for i, a in enumerate(amplitudes):
        single = Simulator(every_block(tmp_path, a), base_step=H, engine="interpreted").run(1.0)
        for name in single.signals:
            bits = single[name].view(np.int64)
            assert np.array_equal(compiled[name][i].view(np.int64), bits), (name, i)
            np.testing.assert_allclose(
                numpy_members[name][i], single[name], rtol=1e-14, atol=1e-16, err_msg=name
            )
