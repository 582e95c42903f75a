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
