"""Hand-made SSP packages for the tests of what a reader refuses: an SSD text, zipped.

:data:`GOOD_SSD` is a small valid SSD (components a and b, a connection, a
parameter binding, units, a default experiment); tests break one thing in it.
The FMUs in these packages are placeholders: every rule is checked before any
FMU is opened.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

GOOD_SSD = """\
<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="pair"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="pair">
    <ssd:Elements>
      <ssd:Component name="a" source="resources/a.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y[1]" kind="output"><ssc:Real unit="N"/></ssd:Connector>
          <ssd:Connector name="k" kind="parameter"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="a">
                <ssv:Parameters>
                  <ssv:Parameter name="k"><ssv:Real value="2.5"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" source="resources/b.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u[1]" kind="input"><ssc:Real unit="N"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y[1]" endElement="b" endConnector="u[1]"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="N"><ssc:BaseUnit kg="1" m="1" s="-2"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="1.5"/>
</ssd:SystemStructureDescription>
"""
PLACEHOLDER_FMUS = {"resources/a.fmu": b"not opened", "resources/b.fmu": b"not opened"}


def write_ssp(
    path: Path, ssd: str | bytes | None = GOOD_SSD, members: dict[str, bytes] | None = None
) -> Path:
    """Zip ``ssd`` as SystemStructure.ssd (None: leave it out) and ``members`` into ``path``."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        if ssd is not None:
            z.writestr("SystemStructure.ssd", ssd)
        for name, data in (PLACEHOLDER_FMUS if members is None else members).items():
            z.writestr(name, data)
    return path


def line_of(text: str, marker: str) -> int:
    """The 1-based line of the first occurrence of ``marker`` in ``text``."""
    return text[: text.index(marker)].count("\n") + 1
