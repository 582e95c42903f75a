"""Parts of diagrams as standalone C: Figure 1's controller, a multi-rate part, instances,
parameters changed at run time, guards and values that are not finite.

The simulation is the reference every time: the C of a part, run on the inputs the
part saw in a simulation of the whole diagram, must give the simulation's bits.
Parameters changed at run time are checked against two simulations spliced at the
tick of the change (the run state of the first continued by a simulator of the
diagram built with the new values); two instances in one program against a run
each on its own.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from blocks.cli.common import shipped_diagram
from blocks.codegen.errors import CodegenError
from blocks.codegen.generate import generate_part, write_part
from blocks.codegen.group import selected_names
from blocks.codegen.sil import check_part, run_cases, sil_case
from blocks.diagram_file import load_diagram
from blocks.engine import Simulator
from blocks.library import block_class
from tests.fmu.block_cases import DT, RandomSource, driven

from .c_tools import STRICT, compile_c, gcc


def shipped(name: str):
    return load_diagram(shipped_diagram(name))


def test_figure1s_controller_is_bit_equal_to_the_simulation_over_the_whole_run(tmp_path):
    cc = gcc()
    loaded = shipped("figure1.yaml")
    names = selected_names(loaded.diagram, without="arm")
    report = check_part(
        loaded.diagram,
        names,
        name="controller",
        base_step=loaded.base_step,
        duration=loaded.duration,
        folder=tmp_path,
        compiler=cc,
    )
    assert report.steps_run == report.steps_simulated == 10001
    assert report.bit_equal, "\n".join(report.lines())
    assert {o.port for o in report.outputs} >= {"controller.Fa", "controller.theta_hat"}
    # The run moves: the arm touches the wall and the estimate adapts.
    assert report.instance_bytes > 8 * (8 + 46)  # states and held values at least
    assert report.operations_mean > 100


def test_the_float_controller_is_measured_against_the_double_simulation(tmp_path):
    cc = gcc()
    loaded = shipped("figure1.yaml")
    report = check_part(
        loaded.diagram,
        selected_names(loaded.diagram, without="arm"),
        name="controller",
        base_step=loaded.base_step,
        precision="float",
        duration=2.0,
        compiler=cc,
    )
    assert report.steps_run == report.steps_simulated and report.status is None
    assert not report.bit_equal  # single precision: not the same bits, ...
    force = next(o for o in report.outputs if o.port == "controller.Fa")
    assert 0.0 < force.relative < 1e-4  # ... but within float's precision of the double run


def test_a_multi_rate_part_runs_its_schedule_inside_the_step(tmp_path):
    cc = gcc()
    loaded = shipped("pid_multirate.yaml")
    names = selected_names(loaded.diagram, without="plant")
    part = generate_part(loaded.diagram, names, name="loop", base_step=loaded.base_step)
    assert len(part.program.phases) == 10  # the PID every 10 ticks of the 1 ms base step
    assert part.operations.most > part.operations.mean
    report = check_part(
        loaded.diagram, names, name="loop", base_step=loaded.base_step, duration=4.0, compiler=cc
    )
    assert report.steps_run == 4001 and report.bit_equal, "\n".join(report.lines())


def _pid(**changed):
    values = dict(Kp=2.0, Ki=1.5, Kd=0.05, Tf=0.05, dt=DT, lower=-1.5, upper=1.2)
    return block_class("pid")(**{**values, **changed})


def _spliced(inputs: np.ndarray, at: int, before: dict, after: dict) -> np.ndarray:
    """The pid's output when its parameters change from ``before`` to ``after`` at tick ``at``."""
    rows: list = []
    state = None
    for end, values in ((at, before), (len(inputs), after)):
        d = driven(_pid(**values), {"e": inputs[:, None]})
        d.record("b.u")
        simulator = Simulator(d, base_step=DT, engine="interpreted")
        state = simulator.initial_state() if state is None else state
        logs = {"recorder": rows}
        simulator.advance(state, end, logs)
        assert state.k == end
    return np.array([r[1] for r in rows])


def _c_array(name: str, values: np.ndarray) -> str:
    body = ", ".join(repr(float(v)) for v in values)
    return f"static const double {name}[{len(values)}] = {{{body}}};"


def test_two_instances_do_not_interfere_and_a_parameter_set_at_run_time_takes_effect(tmp_path):
    cc = gcc()
    n, at = 1500, 600
    rng = np.random.default_rng(4)
    a_in, b_in = rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n)
    part = generate_part(driven(_pid(), {"e": a_in[:, None]}), ["b"], name="ctl")
    assert [m.name for m in part.members.parameters] == ["Kp", "Kd"]  # Ki: a derived value
    write_part(part, tmp_path)
    (tmp_path / "two.c").write_text(
        "\n".join(
            [
                "#include <stdio.h>",
                '#include "ctl.h"',
                _c_array("a_in", a_in),
                _c_array("b_in", b_in),
                "int main(void) {",
                "    ctl_t a, b;",
                "    int k;",
                "    ctl_init(&a);",
                "    ctl_init(&b);",
                f"    for (k = 0; k < {n}; ++k) {{",
                f"        if (k == {at}) {{ b.parameters.Kp = 3.5; b.parameters.Kd = 0.02; }}",
                "        a.inputs.e = a_in[k];",
                "        b.inputs.e = b_in[k];",
                "        if (ctl_step(&b) != CTL_OK || ctl_step(&a) != CTL_OK) return 1;",
                '        printf("%.17g,%.17g\\n", a.outputs.u, b.outputs.u);',
                "    }",
                "    return 0;",
                "}",
                "",
            ]
        )
    )
    compile_c(cc, [*STRICT, "-o", "two", "two.c", "ctl.c", "-lm"], tmp_path)
    done = subprocess.run([str(tmp_path / "two")], capture_output=True, text=True, check=True)
    got = np.array([[float(x) for x in line.split(",")] for line in done.stdout.split()])
    alone = _spliced(a_in, n, {}, {})
    changed = _spliced(b_in, at, {}, {"Kp": 3.5, "Kd": 0.02})
    unchanged = _spliced(b_in, n, {}, {})
    assert np.array_equal(got[:, 0], alone)  # a: as if b did not exist
    assert np.array_equal(got[:, 1], changed)  # b: the new gains from tick `at` on
    assert np.array_equal(changed[:at], unchanged[:at])
    assert np.max(np.abs(changed[at:] - unchanged[at:])) > 1e-3  # ... and they matter


def _failing(block, values: np.ndarray):
    return driven(block, {port.name: values for port in block.input_ports})


def test_a_guard_or_a_value_that_is_not_finite_returns_a_status_naming_the_block(tmp_path):
    cc = gcc()
    good = np.full((101, 1), 0.5)
    zero = good.copy()
    zero[40] = 0.0  # divides by zero at tick 40
    negative = good.copy()
    negative[30] = -1.0  # log10 of a negative number at tick 30
    huge = good.copy()
    huge[20] = 1e300  # 1e300 * 1e10 is infinite at tick 20
    cases = {
        "division": (_failing(block_class("divide")(), zero), 40, "its fault condition holds"),
        "domain": (
            _failing(block_class("math")(function="log10"), negative),
            30,
            "an input of log10",
        ),
        "overflow": (_failing(block_class("gain")(K=1e10), huge), 20, "is not finite"),
    }
    sil = [
        sil_case(d, ["b"], name=f"f_{k}", base_step=DT, duration=1.0)
        for k, (d, _, _) in cases.items()
    ]
    for case, (d, tick, _) in zip(sil, cases.values(), strict=True):
        # The simulation stops there, naming the block; it recorded the ticks before.
        assert case.stopped is not None and "'b'" in case.stopped, case.stopped
        # (a guard stops before the tick's row, a value that is not finite after it: kept)
        assert case.steps == tick + ("finite" in case.stopped), case.stopped
        case.inputs = d.blocks["in_u" if "in_u" in d.blocks else "in_u2"].values
        if case.inputs.shape[1] != len(case.part.input_columns):  # divide: u1, u2
            case.inputs = np.hstack([d.blocks["in_u1"].values, d.blocks["in_u2"].values])
    reports = run_cases(sil, tmp_path, compiler=cc)
    for (key, (_, tick, what)), report in zip(cases.items(), reports, strict=True):
        assert report.steps_run == tick, key
        assert report.status is not None and f"step {tick} " in report.status, report.status
        assert "block b: " in report.status and what in report.status, report.status
        assert all(o.bit_equal for o in report.outputs), key  # the steps before, bit for bit
    # The functions a caller uses: the status's block, and its text.
    part = sil[0].part
    (tmp_path / "status.c").write_text(
        "\n".join(
            [
                "#include <stdio.h>",
                '#include "f_division.h"',
                "int main(void) {",
                "    f_division_t m;",
                "    int status;",
                "    f_division_init(&m);",
                "    m.inputs.u1 = 1.0;",
                "    m.inputs.u2 = 0.0;",
                "    status = f_division_step(&m);",
                '    printf("%d|%s|%s|%s\\n", status, f_division_status_block(status),',
                "           f_division_status_text(status), f_division_status_block(0));",
                "    return 0;",
                "}",
                "",
            ]
        )
    )
    write_part(part, tmp_path / "status")
    (tmp_path / "status" / "status.c").write_text((tmp_path / "status.c").read_text())
    compile_c(cc, [*STRICT, "-o", "status", "status.c", "f_division.c", "-lm"], tmp_path / "status")
    done = subprocess.run([str(tmp_path / "status" / "status")], capture_output=True, text=True)
    status, block, text, ok_block = done.stdout.strip().split("|")
    assert int(status) >= 1 and block == "b" and ok_block == ""
    assert text == "block 'b' in output(): its fault condition holds"  # divide says no more


def test_refusals_name_the_block_in_a_part():
    d = driven(block_class("gain")(K=2.0), {"u": np.zeros((3, 1))})
    with pytest.raises(CodegenError) as error:
        generate_part(d, ["b", "in_u"], base_step=DT)
    assert error.value.block == "in_u"
    assert str(error.value).startswith("block 'in_u' does not trace (RandomSource runs Python")
    with pytest.raises(CodegenError, match="the diagram has no block 'nope'"):
        generate_part(d, ["nope"], base_step=DT)
    with pytest.raises(CodegenError, match="would make pid_t, a type of C or POSIX"):
        generate_part(d, ["b"], name="pid", base_step=DT)
    with pytest.raises(CodegenError, match="is not a C identifier"):
        generate_part(d, ["b"], name="two words", base_step=DT)
    assert isinstance(RandomSource(np.zeros((1, 1))), RandomSource)
