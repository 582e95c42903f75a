"""Every library block that traces, generated alone as C, computes the simulation's bits.

Each case of tests/fmu/block_cases.py (one table with the FMU export's tests) is
driven by random inputs, a new value every tick, for 2,000 ticks; its C, compiled
with every other case into ONE program (``-std=c99 -O2 -ffp-contract=off``, all
warnings errors), is run on the inputs the simulation recorded, and every output
must be the same bits as the simulation's at every tick.
"""

from __future__ import annotations

import numpy as np
import pytest

from blocks.codegen.errors import CodegenError
from blocks.codegen.generate import generate_part
from blocks.codegen.sil import run_cases, sil_case
from tests.fmu.block_cases import (
    CASES,
    DT,
    REFUSED,
    base_step_of,
    driven,
    input_table,
    one_block,
    samples_folder,  # noqa: F401 (the fixture of the cases that read a file)
)

from .c_tools import gcc

TICKS = 2000


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """The report of every case, all compiled into one program."""
    cc = gcc()
    cases = []
    for name, case in CASES.items():
        block = case.build()
        diagram = driven(block, input_table(case, block, seed=11, ticks=TICKS))
        cases.append(
            sil_case(
                diagram,
                ["b"],
                name=f"b_{name}",
                base_step=base_step_of(block) or DT,
                duration=TICKS * DT,
                engine="python",
            )
        )
    found = run_cases(cases, tmp_path_factory.mktemp("every-block"), compiler=cc)
    return {name: (case, report) for name, case, report in zip(CASES, cases, found, strict=True)}


@pytest.mark.parametrize("name", list(CASES))
def test_the_c_of_a_block_is_bit_equal_to_the_simulation(reports, name):
    case, report = reports[name]
    assert report.steps_simulated == TICKS + 1
    assert report.status is None and report.steps_run == TICKS + 1, report.status
    assert report.bit_equal, "\n".join(report.lines())
    assert all(o.max_difference == 0.0 for o in report.outputs)
    spread = float(np.max(np.ptp(case.expected, axis=0))) if case.expected.size else 0.0
    assert (spread == 0.0) == CASES[name].steady, "the run does not exercise the block"


@pytest.mark.parametrize("name", list(REFUSED))
def test_a_block_that_cannot_be_generated_is_refused_naming_it_and_why(name):
    build, why = REFUSED[name]
    with pytest.raises(CodegenError) as error:
        generate_part(one_block_named(build()), ["the_block"], base_step=DT)
    assert str(error.value).startswith(f"block 'the_block' {why}"), str(error.value)
    assert error.value.block == "the_block"


def one_block_named(block):
    d = one_block(block)
    d.blocks["the_block"] = d.blocks.pop("b")
    return d
