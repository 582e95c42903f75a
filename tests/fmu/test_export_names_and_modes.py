"""What an export writes into XML is text XML can hold; names are FMI's; files honour the umask.

A control character in the diagram's name gave a malformed modelDescription.xml
and exit code 0; a 300-character ``--name`` a bare linker error ("File name too
long"); exported FMUs and SSP packages were written 0600 whatever the umask.
Now the model name and every variable's name, unit and description are checked
before anything is traced or compiled (exit 2, the diagram file named), ``--name``
must be a model identifier (a C identifier of at most 128 characters), and an
exported file gets 0666 less the umask.
"""

from __future__ import annotations

import os
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from blocks.cli.main import main
from blocks.engine import Diagram
from blocks.library import Constant, UnitDelay
from fmu.errors import FMUExportError
from fmu.export import export_group_fmu, interface
from fmu.export.model_description import ModelInfo, model_description_xml
from fmu.export.variables import ExportVariable
from fmu.names import MAX_IDENTIFIER, model_identifier

from .native_tools import require_c_compiler

DIAGRAM = """\
name: {name}
blocks:
  k: {{type: constant, value: 2.0, unit: {unit}}}
  g: {{type: unit_delay, dt: 0.01}}
connections:
  - k.y -> g.u
"""


def diagram_file(tmp_path: Path, name: str = "pair", unit: str = "N") -> Path:
    path = tmp_path / "pair.yaml"
    path.write_text(DIAGRAM.format(name=name, unit=unit))
    return path


def export(capsys, *argv: str) -> tuple[int, str]:
    code = main(["fmu", "export", *argv])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return code, captured.err


def test_a_control_character_in_the_diagram_name_is_refused(tmp_path, capsys, monkeypatch):
    path = diagram_file(tmp_path, name='"ctrl\\x01room"')  # YAML's escape: U+0001
    monkeypatch.setattr("fmu.export.plan_part", _not_reached)  # refused before tracing
    out = tmp_path / "pair.fmu"
    code, err = export(capsys, str(path), "--blocks", "k,g", "-o", str(out))
    assert code == 2
    assert err == (
        f"blocks fmu export: error: {path}: the model name 'ctrl\\x01room_part', from the "
        "diagram's name, has the character U+0001 at position 5, which XML cannot hold; give "
        "the FMU a model name (--name, or model_name=)\n"
    )
    assert not out.exists()


def test_a_control_character_in_a_unit_is_refused_naming_the_variable(tmp_path, capsys):
    path = diagram_file(tmp_path, unit='"N\\x07"')
    code, err = export(capsys, str(path), "k", "-o", str(tmp_path / "p.fmu"))
    assert code == 2
    assert err == (
        f"blocks fmu export: error: {path}: modelDescription.xml: variable 'y[1]': its unit "
        "'N\\x07' has the character U+0007 at position 2, which XML cannot hold\n"
    )
    assert not (tmp_path / "p.fmu").exists()


@pytest.mark.parametrize(
    ("name", "said"),
    [
        ("n" * 300, "has 300 characters, more than the 128 of a model identifier"),
        ("two words", "is not a model identifier (a C identifier: ASCII letters, digits and _"),
        ("1st", "is not a model identifier"),
        ("caf\u00e9", "is not a model identifier"),
        ("tab\there", "is not a model identifier"),
    ],
)
def test_a_name_that_is_no_model_identifier_is_refused_at_once(
    name, said, tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr("blocks.diagram_file.load_diagram", _not_reached)  # before any work
    code, err = export(capsys, str(diagram_file(tmp_path)), "g", "--name", name)
    assert code == 2
    assert err.startswith("blocks fmu export: error: --name: the model name ")
    assert said in err and len(err.splitlines()) == 1
    assert not list(tmp_path.glob("*.fmu"))


def test_the_python_api_refuses_the_same_names():
    d = Diagram("pair")
    d.add("k", Constant(2.0))
    with pytest.raises(FMUExportError, match="has 129 characters"):
        interface(d, ["k"], base_step=0.01, model_name="m" * (MAX_IDENTIFIER + 1))
    with pytest.raises(FMUExportError, match="'a.b' is not a model identifier"):
        export_group_fmu(d, ["k"], "unused.fmu", model_name="a.b")
    assert interface(d, ["k"], 0.01, model_name="m" * MAX_IDENTIFIER).model_name == "m" * 128
    d.name = "x" * 200
    d.add("g", UnitDelay(dt=0.01))
    with pytest.raises(FMUExportError, match="from the diagram's name, makes a model identifier"):
        interface(d, ["k", "g"])


def test_identifiers_made_from_names_are_ascii():
    assert model_identifier("caf\u00e9 au lait") == "caf__au_lait"
    assert model_identifier("2nd") == "m_2nd"


def _info() -> ModelInfo:
    return ModelInfo("m", "m", "{0}", "a model", 0.01)


def test_markup_in_descriptions_is_escaped():
    text = 'gain <K> & "offset"'
    rows = [ExportVariable("y", 0, "output", description=text, unit="N/m")]
    xml = model_description_xml(_info(), rows, [], "2.0")
    (variable,) = ET.fromstring(xml).iter("ScalarVariable")
    assert variable.get("description") == text


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_what_xml_cannot_hold_is_refused_naming_the_variable(fmi_version):
    rows = [ExportVariable("y", 0, "output", description="bell\x07")]
    with pytest.raises(FMUExportError) as error:
        model_description_xml(_info(), rows, [], fmi_version)
    assert str(error.value) == (
        "modelDescription.xml: variable 'y': its description 'bell\\x07' has the character "
        "U+0007 at position 5, which XML cannot hold"
    )
    rows = [ExportVariable("y", 0, "output")]
    with pytest.raises(FMUExportError, match=r"<fmiModelDescription> attribute modelName"):
        model_description_xml(ModelInfo("m\x00", "m", "{0}", "", 0.01), rows, [], fmi_version)


def test_an_fmi2_name_off_the_structured_convention_is_refused():
    rows = [ExportVariable("caf\u00e9.y[1]", 0, "output")]
    with pytest.raises(FMUExportError, match="'café.y\\[1\\]' is not legal under the structured"):
        model_description_xml(_info(), rows, [], "2.0")
    model_description_xml(_info(), rows, [], "3.0")  # FMI 3.0: flat names, any text


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077])
def test_an_exported_fmu_and_package_honour_the_umask(mask, tmp_path, capsys):
    require_c_compiler()
    path = diagram_file(tmp_path)
    old = os.umask(mask)
    try:
        code, err = export(capsys, str(path), "g", "-o", str(tmp_path / "g.fmu"))
        assert code == 0, err
        ssp = tmp_path / "pair.ssp"
        code = main(["ssp", "export", str(path), "--duration", "0.1", "-o", str(ssp)])
        assert code == 0, capsys.readouterr().err
    finally:
        os.umask(old)
    for file in (tmp_path / "g.fmu", ssp):
        assert stat.S_IMODE(file.stat().st_mode) == 0o666 & ~mask, file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.fmu", "pair.ssp", "pair.yaml"]


def test_an_ssp_export_refuses_a_diagram_name_xml_cannot_hold(tmp_path, capsys):
    path = diagram_file(tmp_path, name='"ctrl\\x1broom"')
    code = main(["ssp", "export", str(path), "--duration", "0.1", "-o", str(tmp_path / "x.ssp")])
    err = capsys.readouterr().err
    assert code == 2
    assert err == (
        f"{path}: the diagram's name 'ctrl\\x1broom' has the character U+001B at position 5, "
        "which XML cannot hold\n"
    )
    assert not (tmp_path / "x.ssp").exists()


def _not_reached(*args, **kwargs):
    raise AssertionError("reached work that the refusal comes before")
