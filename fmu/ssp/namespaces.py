"""The XML namespaces, MIME types and file names that SSP 1.0 fixes, in one place."""

from __future__ import annotations

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSB = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"

#: Prefix -> namespace, as the writer declares them and messages spell element names.
PREFIXES = {"ssd": SSD, "ssc": SSC, "ssv": SSV, "ssm": SSM, "ssb": SSB}
_BY_URI = {uri: prefix for prefix, uri in PREFIXES.items()}

#: The default SSD every SSP must hold at its root (SSP 1.0, 3).
DEFAULT_SSD = "SystemStructure.ssd"

FMU_TYPE = "application/x-fmu-sharedlibrary"
SSD_TYPE = "application/x-ssp-definition"
SSP_TYPE = "application/x-ssp-package"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
PARAMETER_MAPPING_TYPE = "application/x-ssp-parameter-mapping"

#: The annotation in which blocks writes which signals a run of the package records.
RECORD_ANNOTATION = "org.blocks.ssp.record"
#: The namespace of that annotation's content.
BLOCKS = "urn:blocks:ssp:1"


def q(prefix: str, local: str) -> str:
    """The Clark name ``{namespace}local`` of ``prefix:local`` (``q("ssd", "System")``)."""
    return f"{{{PREFIXES[prefix]}}}{local}"


def short(tag: str) -> str:
    """``ssd:System`` for ``{http://.../SystemStructureDescription}System``; others as given."""
    if tag.startswith("{"):
        uri, _, local = tag[1:].partition("}")
        prefix = _BY_URI.get(uri)
        return f"{prefix}:{local}" if prefix else f"{{{uri}}}{local}"
    return tag
