"""A path that is not a readable diagram file: one line naming it, exit 2, no traceback."""

from __future__ import annotations

import pytest

from blocks.cli.main import main
from blocks.diagram_file import load_diagram
from blocks.errors import DiagramError


def message_of(path) -> str:
    with pytest.raises(DiagramError) as info:
        load_diagram(path)
    return str(info.value)


def test_a_missing_file(tmp_path):
    assert message_of(tmp_path / "nope.yaml") == f"{tmp_path / 'nope.yaml'}: no such diagram file"


def test_a_folder(tmp_path):
    assert message_of(tmp_path) == f"{tmp_path}: is a folder; give a diagram file (YAML)"


def test_a_binary_file(tmp_path):
    path = tmp_path / "picture.yaml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x01")
    assert message_of(path) == f"{path}: not a diagram file: not UTF-8 text (byte 0)"


@pytest.mark.parametrize("command", ["run", "check", "show"])
def test_the_commands_exit_2_with_one_line(tmp_path, capsys, command):
    assert main([command, str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == f"{tmp_path}: is a folder; give a diagram file (YAML)\n"


def test_a_missing_file_named_like_a_shipped_diagram_says_where_that_one_is(tmp_path):
    from blocks.cli.common import shipped_diagram

    shipped = shipped_diagram("figure1.yaml")
    missing = tmp_path / "diagrams" / "figure1.yaml"  # the README's path, run from elsewhere
    assert message_of(missing) == (
        f"{missing}: no such diagram file; blocks ships one of that name: {shipped}"
    )


@pytest.mark.parametrize("command", [["analyze"], ["fmu", "export"]])
def test_analyze_and_fmu_export_give_the_same_hint(tmp_path, capsys, command):
    missing = tmp_path / "figure1.yaml"
    argv = [*command, str(missing)] + (["arm"] if command[0] == "fmu" else [])
    assert main(argv) == 2
    assert "no such diagram file; blocks ships one of that name: " in capsys.readouterr().err
