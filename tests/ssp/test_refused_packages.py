"""A hostile or invalid package is refused cleanly: its file, member, line and the rule, exit 2.

Every case goes through ``blocks run``, as a user meets it: one line per
mistake (``file.ssp:SystemStructure.ssd:LINE: message (SSP 1.0, section)``),
no traceback, exit code 2, and nothing unpacked or loaded before the checks.
"""

from __future__ import annotations

import stat
import zipfile

import pytest

import fmu.ssp.archive as ssp_archive
from blocks.cli.main import main
from fmu.ssp.errors import SSPFileError
from fmu.ssp.reader import read_package
from tests.fmu.zip_directories import directory_zip

from .ssp_files import GOOD_SSD, PLACEHOLDER_FMUS, line_of, write_ssp


def run_refused(path, tmp_path, capsys) -> str:
    """``blocks run path``: asserts exit 2 and no traceback; returns what it printed."""
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plots"])
    captured = capsys.readouterr()
    assert code == 2, captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    assert not (tmp_path / "out").exists()
    return captured.err


def broken(old: str, new: str) -> str:
    assert old in GOOD_SSD
    return GOOD_SSD.replace(old, new, 1)


def test_the_good_package_passes_every_check(tmp_path):
    read = read_package(str(write_ssp(tmp_path / "good.ssp")))
    assert [c.name for c in read.structure.components] == ["a", "b"]
    assert read.structure.component("a").parameters[0].value == 2.5


def _zip_with(path, info: zipfile.ZipInfo, data: bytes = b"x"):
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", GOOD_SSD)
        for name, content in PLACEHOLDER_FMUS.items():
            z.writestr(name, content)
        z.writestr(info, data)
    return path


@pytest.mark.parametrize(
    ("member", "said"),
    [
        ("../evil.txt", "archive member '../evil.txt' points outside the package"),
        ("resources/../../evil.txt", "archive member 'resources/../../evil.txt' points outside"),
        ("/etc/evil.txt", "archive member '/etc/evil.txt' has an absolute path"),
        ("C:/evil.txt", "archive member 'C:/evil.txt' has an absolute path"),
    ],
)
def test_a_member_outside_the_package_is_refused(member, said, tmp_path, capsys):
    path = _zip_with(tmp_path / "bad.ssp", zipfile.ZipInfo(member))
    err = run_refused(path, tmp_path, capsys)
    assert f"{path}: {said}" in err and "(SSP 1.0, 3 System Structure Package)" in err


def test_a_symbolic_link_member_is_refused(tmp_path, capsys):
    info = zipfile.ZipInfo("resources/link.fmu")
    info.create_system = 3
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    err = run_refused(_zip_with(tmp_path / "bad.ssp", info, b"/etc/passwd"), tmp_path, capsys)
    assert "archive member 'resources/link.fmu' is a symbolic link" in err


def test_too_many_files_or_bytes_are_refused(tmp_path, capsys, monkeypatch):
    path = write_ssp(tmp_path / "big.ssp")
    monkeypatch.setattr(ssp_archive, "MAX_FILES", 2)
    assert "holds 3 files, more than 2" in run_refused(path, tmp_path, capsys)
    monkeypatch.setattr(ssp_archive, "MAX_FILES", 10)
    monkeypatch.setattr(ssp_archive, "MAX_BYTES", 500)
    assert "unpacks to more than 500 bytes; refusing" in run_refused(path, tmp_path, capsys)


def test_a_million_members_are_refused_before_the_directory_is_read(tmp_path, capsys, monkeypatch):
    path = directory_zip(tmp_path / "million.ssp", 1_000_000)

    def not_listed(*args, **kwargs):
        raise AssertionError("zipfile parsed the directory")

    monkeypatch.setattr(zipfile, "ZipFile", not_listed)
    err = run_refused(path, tmp_path, capsys)
    assert f"{path}: holds 1000000 files, more than 10000" in err


def test_not_a_zip_and_no_ssd_are_refused(tmp_path, capsys):
    text = tmp_path / "text.ssp"
    text.write_text("hello")
    assert f"{text}: is not a zip archive" in run_refused(text, tmp_path, capsys)
    empty = write_ssp(tmp_path / "empty.ssp", ssd=None)
    assert f"{empty}: has no SystemStructure.ssd at its root" in run_refused(
        empty, tmp_path, capsys
    )
    missing = tmp_path / "missing.ssp"
    assert "no such file" in run_refused(missing, tmp_path, capsys)


def test_malformed_xml_is_refused_with_its_line(tmp_path, capsys):
    ssd = broken('<ssd:Component name="b"', '<ssd:Component name="b" <oops')
    path = write_ssp(tmp_path / "bad.ssp", ssd)
    err = run_refused(path, tmp_path, capsys)
    line = line_of(ssd, "<oops")
    assert f"{path}:SystemStructure.ssd:{line}: not well-formed XML" in err
    assert "(SSP 1.0, 5 System Structure Description)" in err


@pytest.mark.parametrize(
    "prolog",
    [
        '<!DOCTYPE x [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n',
        '<!DOCTYPE x [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;&a;&a;">]>\n',
    ],
    ids=["external-entity", "entity-expansion"],
)
def test_a_doctype_is_refused_before_parsing(prolog, tmp_path, capsys):
    head, rest = GOOD_SSD.split("\n", 1)
    ssd = f"{head}\n{prolog}{rest}".replace('name="pair">', 'name="&xxe;">', 1)
    path = write_ssp(tmp_path / "bad.ssp", ssd)
    err = run_refused(path, tmp_path, capsys)
    assert f"{path}:SystemStructure.ssd:2: a DOCTYPE declaration is not allowed" in err
    assert "root:" not in err  # nothing of /etc/passwd


def test_an_undeclared_entity_is_malformed_xml(tmp_path, capsys):
    path = write_ssp(tmp_path / "bad.ssp", broken('name="pair">', 'name="&xxe;">'))
    assert "not well-formed XML: Entity 'xxe' not defined" in run_refused(path, tmp_path, capsys)


def test_a_component_source_that_is_not_in_the_package(tmp_path, capsys):
    ssd = broken('source="resources/b.fmu"', 'source="resources/c.fmu"')
    path = write_ssp(tmp_path / "bad.ssp", ssd)
    err = run_refused(path, tmp_path, capsys)
    line = line_of(ssd, 'source="resources/c.fmu"')
    assert (
        f"{path}:SystemStructure.ssd:{line}: ssd:Component 'b' source 'resources/c.fmu' is not "
        "in the package (no member 'resources/c.fmu') (SSP 1.0, 5.4 Component)"
    ) in err


@pytest.mark.parametrize(
    ("source", "said"),
    [
        ("../a.fmu", "'../a.fmu' points outside the package"),
        ("file:///tmp/a.fmu", "is not a relative URI"),
        ("/resources/a.fmu", "is not a relative URI"),
    ],
)
def test_a_component_source_outside_the_package(source, said, tmp_path, capsys):
    path = write_ssp(tmp_path / "bad.ssp", broken('source="resources/b.fmu"', f'source="{source}"'))
    assert said in run_refused(path, tmp_path, capsys)


def test_a_connection_to_an_unknown_connector(tmp_path, capsys):
    ssd = broken('endConnector="u[1]"', 'endConnector="u[9]"')
    path = write_ssp(tmp_path / "bad.ssp", ssd)
    err = run_refused(path, tmp_path, capsys)
    line = line_of(ssd, 'endConnector="u[9]"')
    assert (
        f"{path}:SystemStructure.ssd:{line}: ssd:Connection endConnector 'u[9]' is not a connector "
        "of component 'b' (SSP 1.0, 5.3.2 Connections)"
    ) in err


def test_a_connection_to_an_unknown_element(tmp_path, capsys):
    path = write_ssp(tmp_path / "bad.ssp", broken('endElement="b"', 'endElement="c"'))
    err = run_refused(path, tmp_path, capsys)
    assert "endElement 'c' is not an element of system 'pair' (its elements: a, b)" in err


def test_a_duplicate_component_name(tmp_path, capsys):
    ssd = broken('<ssd:Component name="b"', '<ssd:Component name="a"')
    path = write_ssp(tmp_path / "bad.ssp", ssd)
    err = run_refused(path, tmp_path, capsys)
    line = line_of(ssd, '<ssd:Component name="a" source="resources/b.fmu"')
    assert (
        f"{path}:SystemStructure.ssd:{line}: ssd:Component name 'a' is used twice in system "
        "'pair' (first at line 8) (SSP 1.0, 5.2 Common Model Element Type)"
    ) in err


#: Another tool's XML in annotations, as ecos writes a scenario: its elements repeat ``id``
#: attributes (not SSP ids) and one even looks like an SSP element.
SCENARIO = """<ssd:DefaultExperiment startTime="0" stopTime="1.5">
    <ssd:Annotations>
      <ssc:Annotation type="org.example.scenario">
        <sc:Scenario xmlns:sc="http://example.org/scenario" name="steps">
          <sc:action t="0.5"><sc:variable id="a::k"><sc:real value="1"/></sc:variable></sc:action>
          <sc:action t="1.0"><sc:variable id="a::k"><sc:real value="2"/></sc:variable></sc:action>
          <ssd:Component name="a" source="elsewhere.fmu" id="a::k"/>
        </sc:Scenario>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>"""


def test_annotation_content_is_not_read_as_ssp(tmp_path):
    ssd = broken('<ssd:DefaultExperiment startTime="0" stopTime="1.5"/>', SCENARIO)
    read = read_package(str(write_ssp(tmp_path / "scenario.ssp", ssd)))
    assert [c.name for c in read.structure.components] == ["a", "b"]


def test_ids_outside_annotations_are_still_unique(tmp_path, capsys):
    ssd = broken('<ssd:Component name="a"', '<ssd:Component id="x" name="a"').replace(
        '<ssd:Component name="b"', '<ssd:Component id="x" name="b"'
    )
    ssd = ssd.replace('<ssd:DefaultExperiment startTime="0" stopTime="1.5"/>', SCENARIO)
    path = write_ssp(tmp_path / "bad.ssp", ssd)
    err = run_refused(path, tmp_path, capsys)
    line = line_of(ssd, '<ssd:Component id="x" name="b"')
    assert f"{path}:SystemStructure.ssd:{line}: id 'x' is used twice in the file" in err
    assert "'a::k'" not in err


def test_an_unknown_kind(tmp_path, capsys):
    ssd = broken('kind="input"', 'kind="sideways"')
    path = write_ssp(tmp_path / "bad.ssp", ssd)
    err = run_refused(path, tmp_path, capsys)
    line = line_of(ssd, 'kind="sideways"')
    assert (
        f"{path}:SystemStructure.ssd:{line}: ssd:Connector kind='sideways' must be one of input, "
        "output, parameter, calculatedParameter, inout (SSP 1.0, 5.2.1 Connectors)"
    ) in err


@pytest.mark.parametrize(
    ("old", "new", "said"),
    [
        ('version="1.0" name="pair"', 'version="2.0" name="pair"', "version='2.0' must be 1.0"),
        ('stopTime="1.5"', 'stopTime="soon"', "stopTime='soon' must be a number (xs:double)"),
        (' name="pair">', ">", "ssd:System needs the attribute 'name' (SSP 1.0, 5.3 System)"),
        ("<ssd:Units>", "<ssd:Bogus/><ssd:Units>", "ssd:Bogus is not allowed here"),
        (
            '<ssv:Real value="2.5"/>',
            '<ssv:Real value="2.5"/><ssv:Integer value="2"/>',
            "not allowed",
        ),
        (
            '<ssc:Real unit="N"/></ssd:Connector>\n          <ssd:Connector name="k"',
            '<ssc:Real unit="kN"/></ssd:Connector>\n          <ssd:Connector name="k"',
            "unit 'kN' of connector 'y[1]' is not defined in ssd:Units",
        ),
        (
            'endConnector="u[1]"/>',
            'endConnector="u[1]"/>\n      <ssd:Connection '
            'startElement="a" startConnector="y[1]" endElement="b" endConnector="u[1]"/>',
            "drives input b.u[1] a second time",
        ),
        (
            'startConnector="y[1]" endElement="b" endConnector="u[1]"',
            'startConnector="k" endElement="b" endConnector="u[1]"',
            "is not an allowed connection",
        ),
        (
            '<ssv:Parameter name="k">',
            '<ssv:Parameter name="k"><ssv:Real value="1"/></ssv:Parameter><ssv:Parameter name="k">',
            "ssv:Parameter 'k' is given twice",
        ),
        (
            "<ssd:ParameterValues>",
            '<ssd:ParameterValues><ssd:System name="x"/>',
            "ssd:ParameterValues must hold one ssv:ParameterSet",
        ),
        (
            'name="b" source',
            'name="b" colour="red" source',
            "ssd:Component has no attribute 'colour'",
        ),
    ],
    ids=[
        "version",
        "double",
        "required",
        "unknown-element",
        "two-types",
        "undefined-unit",
        "driven-twice",
        "kinds",
        "duplicate-parameter",
        "parameter-values",
        "unknown-attribute",
    ],
)
def test_structure_rules(old, new, said, tmp_path, capsys):
    path = write_ssp(tmp_path / "bad.ssp", broken(old, new))
    err = run_refused(path, tmp_path, capsys)
    assert said in err
    assert f"{path}:SystemStructure.ssd:" in err and "(SSP 1.0, " in err


def test_every_mistake_is_reported_at_once(tmp_path):
    ssd = broken('kind="input"', 'kind="sideways"').replace('stopTime="1.5"', 'stopTime="x"')
    with pytest.raises(SSPFileError) as caught:
        read_package(str(write_ssp(tmp_path / "bad.ssp", ssd)))
    assert len(caught.value.errors) == 2


def test_what_blocks_does_not_import_is_said_plainly(tmp_path, capsys):
    nested = broken(
        "</ssd:Elements>",
        '<ssd:System name="inner"><ssd:Connectors><ssd:Connector name="k" kind="parameter">'
        "<ssc:Real/></ssd:Connector></ssd:Connectors></ssd:System></ssd:Elements>",
    )
    err = run_refused(write_ssp(tmp_path / "nested.ssp", nested), tmp_path, capsys)
    assert (
        "blocks does not import a parameter connector of a nested system ('inner': 'k'); "
        "its inputs and outputs only"
    ) in err
    scaled = broken(
        'endConnector="u[1]"/>',
        'endConnector="u[1]"><ssc:LinearTransformation factor="2"/></ssd:Connection>',
    )
    err = run_refused(write_ssp(tmp_path / "scaled.ssp", scaled), tmp_path, capsys)
    assert "blocks does not import connection transformations (ssc:LinearTransformation)" in err


def test_system_bindings_and_ssv_files_are_read(tmp_path):
    ssv = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssv:ParameterSet version="1.0" name="tuning" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">\n'
        '  <ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="7"/></ssv:Parameter>'
        "</ssv:Parameters>\n</ssv:ParameterSet>\n"
    )
    binding = (
        '<ssd:ParameterBindings><ssd:ParameterBinding source="resources/tuning.ssv" prefix="a."/>'
        "</ssd:ParameterBindings>\n    <ssd:Elements>"
    )
    ssd = broken("<ssd:Elements>", binding)
    members = {**PLACEHOLDER_FMUS, "resources/tuning.ssv": ssv.encode()}
    structure = read_package(str(write_ssp(tmp_path / "bound.ssp", ssd, members))).structure
    assert [(p.name, p.value) for p in structure.component("a").parameters] == [
        ("k", 2.5),
        ("k", 7.0),  # the system's binding comes last: it wins (SSP 1.0, 5.2.3)
    ]
    bad = ssv.replace('value="7"', 'value="seven"').encode()
    members["resources/tuning.ssv"] = bad
    with pytest.raises(SSPFileError, match=r"tuning.ssv:3: ssv:Real value='seven' must be a num"):
        read_package(str(write_ssp(tmp_path / "bad.ssp", ssd, members)))


def test_signal_dictionaries_are_not_imported(tmp_path, capsys):
    ssd = broken(
        "</ssd:Connections>",
        '</ssd:Connections>\n    <ssd:SignalDictionaries><ssd:SignalDictionary name="bus"/>'
        "</ssd:SignalDictionaries>",
    )
    err = run_refused(write_ssp(tmp_path / "bus.ssp", ssd), tmp_path, capsys)
    assert "blocks does not import signal dictionaries" in err
