"""``blocks analyze`` mistakes: a bad --at or --out is a one-line usage error and writes nothing."""

from __future__ import annotations

from pathlib import Path

import pytest

from blocks.cli.analyze import main

FIGURE1 = Path(__file__).resolve().parents[2] / "diagrams" / "figure1.yaml"


@pytest.mark.parametrize("at", ["-1", "nan", "inf"])
def test_a_negative_or_non_finite_time_is_a_usage_error(at, capsys, tmp_path):
    out = tmp_path / "figures"
    code = main([str(FIGURE1), "--closed-loop", "--at", at, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert (
        err.strip()
        == f"blocks analyze: error: --at {float(at):g}: the time to linearize at must be >= 0 s"
    )
    assert not out.exists()


def test_out_pointing_at_a_file(capsys, tmp_path):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    code = main([str(FIGURE1), "impedance", "--out", str(a_file)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip() == f"blocks analyze: error: --out {a_file}: it is a file, not a folder"
    code = main([str(FIGURE1), "impedance", "--out", str(a_file / "sub")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip() == (
        f"blocks analyze: error: --out {a_file / 'sub'}: {a_file} is a file, not a folder"
    )


def test_a_mistake_makes_no_output_folder(capsys, tmp_path):
    out = tmp_path / "new" / "figures"
    assert main([str(FIGURE1), "no_such_block", "--out", str(out)]) == 2
    assert "no block called 'no_such_block'" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


def test_a_block_that_cannot_be_linearized_is_named_before_anything_runs():
    from blocks import Block, Diagram
    from blocks.analysis import linearize_loop
    from blocks.errors import DiagramError

    class Opaque(Block):
        linearizable = False
        type_name = "opaque"

        def __init__(self):
            super().__init__(outputs={"y": 1}, feedthrough=False, sample_time=0.01)

        def initial_state(self):
            return (0.0,)

        def output(self, t, state, inputs):
            raise AssertionError("must not run")

        def update(self, t, state, inputs):
            raise AssertionError("must not run")

    diagram = Diagram()
    diagram.add("model", Opaque())
    with pytest.raises(DiagramError, match="block 'model' \\(opaque\\) keeps its state outside"):
        linearize_loop(diagram, at=0.1)


def test_a_members_diagram_is_a_usage_error_not_a_run_failure(capsys):
    argv = [str(FIGURE1), "--closed-loop", "--at", "1", "--no-plots"]
    code = main([*argv, "--set", "ke={members: [500, 1000]}"])
    err = capsys.readouterr().err
    assert code == 2
    assert err == (
        "blocks analyze: error: linearization needs a single run; the diagram carries 2 members "
        "(give each parameter one value)\n"
    )
