"""``blocks ssp inspect`` names ports, wires and recorded signals as a run's results name them.

It printed the SSP connectors (``a.ctl.xd``) where the results of ``blocks run``
say ``a.ctl_xd``; both now come from :mod:`fmu.ssp.to_diagram`'s one naming
(``Ports``, ``recorded_signals``). Inspecting opens no FMU, so the packages here
hold placeholders; tests/ssp/test_round_trip.py compares with a real run.
"""

from __future__ import annotations

from blocks.cli.main import main
from fmu.ssp.namespaces import BLOCKS, RECORD_ANNOTATION

from .ssp_files import GOOD_SSD, write_ssp

#: The good package with a dotted array output ctl.xd[1..2] wired to b.u[1..2], and recorded.
DOTTED = (
    GOOD_SSD.replace(
        '<ssd:Connector name="y[1]" kind="output"><ssc:Real unit="N"/></ssd:Connector>',
        '<ssd:Connector name="ctl.xd[1]" kind="output"><ssc:Real unit="N"/></ssd:Connector>\n'
        '          <ssd:Connector name="ctl.xd[2]" kind="output"><ssc:Real unit="N"/>'
        "</ssd:Connector>",
    )
    .replace(
        '<ssd:Connector name="u[1]" kind="input"><ssc:Real unit="N"/></ssd:Connector>',
        '<ssd:Connector name="u[1]" kind="input"><ssc:Real unit="N"/></ssd:Connector>\n'
        '          <ssd:Connector name="u[2]" kind="input"><ssc:Real unit="N"/></ssd:Connector>\n'
        '          <ssd:Connector name="w" kind="input"><ssc:Real/></ssd:Connector>',
    )
    .replace(
        'startConnector="y[1]" endElement="b" endConnector="u[1]"/>',
        'startConnector="ctl.xd[1]" endElement="b" endConnector="u[1]"/>\n'
        '      <ssd:Connection startElement="a" startConnector="ctl.xd[2]" endElement="b" '
        'endConnector="u[2]"/>',
    )
)


def inspect(path, capsys) -> str:
    assert main(["ssp", "inspect", str(path)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    return captured.out


def test_ports_wires_and_every_output_recorded_are_named_as_results_name_them(tmp_path, capsys):
    assert DOTTED.count("ctl.xd[") == 4
    text = inspect(write_ssp(tmp_path / "dotted.ssp", DOTTED), capsys)
    assert "    outputs: ctl_xd (ctl.xd[1], ctl.xd[2])\n" in text
    assert "    inputs: u (u[1], u[2])\n" in text
    assert "    inputs not connected (at their start values): w\n" in text
    assert "    parameters: k\n" in text and "    values: k=2.5\n" in text
    assert "  connections (2 connectors, 1 wires):\n    a.ctl_xd -> b.u\n" in text
    assert text.endswith("  recorded (no record annotation: every output): a.ctl_xd\n")
    assert "ctl.xd" not in text.replace("(ctl.xd[1], ctl.xd[2])", "")


def test_the_record_annotation_is_named_as_results_name_it(tmp_path, capsys):
    record = (
        f'<ssd:Annotations><ssc:Annotation type="{RECORD_ANNOTATION}">'
        f'<blocks:Record xmlns:blocks="{BLOCKS}">'
        '<blocks:Signal element="a" connector="ctl.xd"/></blocks:Record>'
        "</ssc:Annotation></ssd:Annotations>"
    )
    ssd = DOTTED.replace(
        "</ssd:SystemStructureDescription>", f"  {record}\n</ssd:SystemStructureDescription>"
    )
    text = inspect(write_ssp(tmp_path / "recorded.ssp", ssd), capsys)
    assert text.endswith("  recorded: a.ctl_xd\n")
