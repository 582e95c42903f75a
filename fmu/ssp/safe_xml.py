"""Parsing an SSP's XML files without trusting them: no DTD, no entities, no network, bounded.

An ``.ssd`` or ``.ssv`` comes from wherever the package came from. lxml parses
it with entity resolution, DTD loading and network access off and its default
limits on depth and text size (``huge_tree`` off); a document that declares a
DOCTYPE is refused outright (SSP files never need one, and a DTD is where
entity tricks live). SSP requires UTF-8 (SSP 1.0, 5 and 6).
"""

from __future__ import annotations

from lxml import etree

from fmu.ssp.errors import fail

#: Most bytes an SSD or SSV file may have (64 MiB): far beyond any real system description.
MAX_XML_BYTES = 64 << 20

_PARSER_OPTIONS = {
    "resolve_entities": False,
    "no_network": True,
    "load_dtd": False,
    "dtd_validation": False,
    "huge_tree": False,
    "remove_blank_text": False,
}


def parse_xml(data: bytes, where: str, rule: str) -> etree._Element:
    """The root element of the XML document ``data``; SSPFileError at ``where:LINE`` otherwise.

    ``where`` is ``file.ssp:member``; ``rule`` is the section requiring
    well-formed UTF-8 XML (``"5 System Structure Description"``).
    """
    if len(data) > MAX_XML_BYTES:
        raise fail(where, f"is {len(data)} bytes, more than {MAX_XML_BYTES}; refusing to parse it")
    doctype = data.find(b"<!DOCTYPE")
    if doctype >= 0:
        line = data.count(b"\n", 0, doctype) + 1
        raise fail(
            f"{where}:{line}", "a DOCTYPE declaration is not allowed (no DTD, no entities)", rule
        )
    parser = etree.XMLParser(**_PARSER_OPTIONS)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        line = exc.lineno or 1
        message = (exc.msg or str(exc)).split(", line ")[0]
        raise fail(f"{where}:{line}", f"not well-formed XML: {message}", rule) from exc
    encoding = (root.getroottree().docinfo.encoding or "UTF-8").upper().replace("_", "-")
    if encoding not in ("UTF-8", "UTF8"):
        raise fail(f"{where}:1", f"is encoded as {encoding}; it must be UTF-8", rule)
    if root.getroottree().docinfo.doctype:
        raise fail(f"{where}:1", "a DOCTYPE declaration is not allowed", rule)
    return root
