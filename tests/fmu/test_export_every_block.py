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

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from blocks.engine import Diagram, Simulator
from blocks.engine.block import Block
from blocks.library import block_class, block_types
from fmu.block import FMUBlock
from fmu.errors import FMUExportError
from fmu.export import export_fmu, export_group_fmu, interface

from .block_cases import (
    CASES,
    CONTINUOUS,
    DT,
    PYTHON,
    REFUSED,
    TICKS,
    Case,
    RandomSource,
    _function,
    base_step_of,
    drive,
    input_table,
    make,
    one_block,
    samples_folder,  # noqa: F401 (the fixture of the cases that read a file)
)
from .native_tools import require_c_compiler

#: Outputs of the FMU and of the native block may differ by this much at most.
TOLERANCE = 1e-12

VERSIONED = [pytest.param(name, "2.0", id=f"{name}-fmi2") for name in CASES] + [
    pytest.param(name, "3.0", id=f"{name}-fmi3") for name, case in CASES.items() if case.fmi3
]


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
