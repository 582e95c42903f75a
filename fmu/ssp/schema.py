"""The structure SSP 1.0 gives its XML files, written out as rules and checked element by element.

What the standard's XML Schemas (SystemStructureDescription.xsd,
SystemStructureCommon.xsd, SystemStructureParameterValues.xsd, SSP 1.0) say
about an SSD or SSV, restated here as a table: which child elements each
element may have, in which order and how often; which attributes, which of
them are required, and their types (double, int, boolean, ID, dateTime, the
version pattern, the enumerations such as a connector's ``kind``); that
element-only content holds no text. :func:`check_structure` walks a parsed
document and returns every mistake, each citing the section of the standard
that defines the element. Content the schemas leave open (``xs:any`` in an
annotation, a parameter mapping) is not looked into, except a
ParameterValues' inline ``ssv:ParameterSet``, which is checked by the SSV rules.

The rules between elements (unique names, connection ends that exist, allowed
connections, sources in the archive, units defined) are in
:mod:`fmu.ssp.references`.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field

from lxml import etree

from blocks.errors import DiagramError
from fmu.ssp.errors import problem
from fmu.ssp.namespaces import PARAMETER_SET_TYPE, q, short

# -- attribute types (XML Schema 1.0 lexical spaces) -------------------------------------------

_DOUBLE = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?INF|NaN")
_INT = re.compile(r"[+-]?\d+")
_NCNAME = re.compile(r"[A-Za-z_][\w.\-]*")
_DATETIME = re.compile(r"-?\d{4,}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)?")
_VERSION = re.compile(r"1[.][0-9]+(-.*)?")
_HEX = re.compile(r"([0-9a-fA-F]{2})*")


def _double(text: str) -> str | None:
    return None if _DOUBLE.fullmatch(text.strip()) else "a number (xs:double)"


def _int(text: str) -> str | None:
    value = text.strip()
    if _INT.fullmatch(value) and -(2**31) <= int(value) < 2**31:
        return None
    return "a 32-bit integer (xs:int)"


def _boolean(text: str) -> str | None:
    return None if text.strip() in ("true", "false", "1", "0") else "true or false (xs:boolean)"


def _string(text: str) -> str | None:
    return None


def _nonempty(text: str) -> str | None:
    return None if text else "a non-empty string"


def _normalized(text: str) -> str | None:
    return None if not re.search(r"[\t\n\r]", text) else "without tabs or line breaks"


def _id(text: str) -> str | None:
    return None if _NCNAME.fullmatch(text) else "an XML name (xs:ID)"


def _datetime(text: str) -> str | None:
    return None if _DATETIME.fullmatch(text.strip()) else "a date and time (xs:dateTime)"


def _version(text: str) -> str | None:
    if _VERSION.fullmatch(text) and not re.search(r"[\t\n\r]", text):
        return None
    return "1.0 (this is an SSP 1.x file format; blocks reads SSP 1.0)"


def _doubles(text: str) -> str | None:
    ok = all(_DOUBLE.fullmatch(item) for item in text.split())
    return None if ok else "a list of numbers (xs:double)"


def _hex(text: str) -> str | None:
    return None if _HEX.fullmatch(text.strip()) else "hexadecimal bytes (xs:hexBinary)"


def _one_of(*values: str) -> Callable[[str], str | None]:
    def check(text: str) -> str | None:
        return None if text in values else "one of " + ", ".join(values)

    return check


@dataclass(frozen=True)
class Attr:
    """An attribute: its type check (None when valid, else what it must be) and whether required."""

    check: Callable[[str], str | None] = _string
    required: bool = False


# -- element rules ------------------------------------------------------------------------------


@dataclass
class Rule:
    """An element: the section defining it, its child sequence, its attributes.

    ``children`` is the xs:sequence, each particle a :class:`Particle`;
    ``open`` marks content the schema leaves to any XML (xs:any, lax).
    """

    section: str
    attributes: dict[str, Attr] = field(default_factory=dict)
    children: list[Particle] = field(default_factory=list)
    open: bool = False


@dataclass
class Particle:
    """A step of a sequence: an element of ``choices`` (tag -> rule), ``low``..``high`` times."""

    choices: dict[str, Rule]
    low: int = 0
    high: int | None = 1  # None: unbounded


def _one(tag: str, rule: Rule, low: int = 0, high: int | None = 1) -> Particle:
    return Particle({tag: rule}, low, high)


_BASE = {"id": Attr(_id), "description": Attr()}
_TOP = {
    "author": Attr(),
    "fileversion": Attr(_normalized),
    "copyright": Attr(),
    "license": Attr(),
    "generationTool": Attr(_normalized),
    "generationDateAndTime": Attr(_datetime),
}
_BOX = {name: Attr(_double, required=True) for name in ("x1", "y1", "x2", "y2")}

# Common content (SSC), SSP 1.0 section 4.
ANNOTATION = Rule("4.2 Common XML Child Elements", {"type": Attr(_normalized, True)}, open=True)
ANNOTATIONS_SSC = Rule("4.2 Common XML Child Elements", children=[])
ITEM = Rule("4.4.1.1 Item", {"name": Attr(required=True), "value": Attr(_int, True)})
ENUMERATION = Rule("4.4.1 Enumerations", {**_BASE, "name": Attr(required=True)})
ENUMERATIONS = Rule("4.4.1 Enumerations")
_EXPONENTS = {unit: Attr(_int) for unit in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")}
BASE_UNIT = Rule(
    "4.4.2.1 BaseUnit", {**_EXPONENTS, "factor": Attr(_double), "offset": Attr(_double)}
)
UNIT = Rule("4.4.2 Units", {**_BASE, "name": Attr(required=True)})
UNITS = Rule("4.4.2 Units")
_TYPE = "4.5.1 Type Choice"
TYPE_CHOICE = {
    q("ssc", "Real"): Rule(_TYPE, {"unit": Attr()}),
    q("ssc", "Integer"): Rule(_TYPE),
    q("ssc", "Boolean"): Rule(_TYPE),
    q("ssc", "String"): Rule(_TYPE),
    q("ssc", "Enumeration"): Rule(_TYPE, {"name": Attr(required=True)}),
    q("ssc", "Binary"): Rule(_TYPE, {"mime-type": Attr()}),
}
_TRANSFORM = "4.5.2 Transformation Choice"


def _mapping(check: Callable[[str], str | None]) -> Rule:
    entry = Rule(_TRANSFORM, {"source": Attr(check, True), "target": Attr(check, True)})
    return Rule(_TRANSFORM, children=[_one(q("ssc", "MapEntry"), entry, 1, None)])


TRANSFORMATION_CHOICE = {
    q("ssc", "LinearTransformation"): Rule(
        _TRANSFORM, {"factor": Attr(_double), "offset": Attr(_double)}
    ),
    q("ssc", "BooleanMappingTransformation"): _mapping(_boolean),
    q("ssc", "IntegerMappingTransformation"): _mapping(_int),
    q("ssc", "EnumerationMappingTransformation"): _mapping(_string),
}

ANNOTATIONS_SSC.children = [_one(q("ssc", "Annotation"), ANNOTATION, 1, None)]
ITEM_PARTICLE = _one(q("ssc", "Item"), ITEM, 1, None)
ENUMERATION.children = [ITEM_PARTICLE, _one(q("ssc", "Annotations"), ANNOTATIONS_SSC)]
ENUMERATIONS.children = [_one(q("ssc", "Enumeration"), ENUMERATION, 1, None)]
UNIT.children = [
    _one(q("ssc", "BaseUnit"), BASE_UNIT, 1),
    _one(q("ssc", "Annotations"), ANNOTATIONS_SSC),
]
UNITS.children = [_one(q("ssc", "Unit"), UNIT, 1, None)]


def _annotations(prefix: str) -> Particle:
    """The optional Annotations child, in the namespace of the schema that declares it."""
    return _one(q(prefix, "Annotations"), ANNOTATIONS_SSC)


# Parameter values (SSV), SSP 1.0 section 6.
_VALUE = {
    "Real": Rule("6.2.1 Real", {"value": Attr(_double, True), "unit": Attr()}),
    "Integer": Rule("6.2.2 Integer", {"value": Attr(_int, True)}),
    "Boolean": Rule("6.2.3 Boolean", {"value": Attr(_boolean, True)}),
    "String": Rule("6.2.4 String", {"value": Attr(required=True)}),
    "Enumeration": Rule("6.2.5 Enumeration", {"value": Attr(required=True), "name": Attr()}),
    "Binary": Rule("6.2.6 Binary", {"mime-type": Attr(), "value": Attr(_hex, True)}),
}
PARAMETER = Rule(
    "6.2 Parameters",
    {**_BASE, "name": Attr(required=True)},
    [Particle({q("ssv", k): v for k, v in _VALUE.items()}, 1, 1), _annotations("ssv")],
)
PARAMETERS = Rule("6.2 Parameters", children=[_one(q("ssv", "Parameter"), PARAMETER, 0, None)])
PARAMETER_SET = Rule(
    "6.1 ParameterSet",
    {"version": Attr(_version, True), **_BASE, "name": Attr(required=True), **_TOP},
    [
        _one(q("ssv", "Parameters"), PARAMETERS, 1),
        _one(q("ssv", "Enumerations"), ENUMERATIONS),
        _one(q("ssv", "Units"), UNITS),
        _annotations("ssv"),
    ],
)

# System structure description (SSD), SSP 1.0 section 5.
_SOURCE_BASE = Attr(_one_of("SSD", "component"))
CONNECTOR_GEOMETRY = Rule(
    "5.2.1.1 ConnectorGeometry", {"x": Attr(_double, True), "y": Attr(_double, True)}
)
KINDS = ("input", "output", "parameter", "calculatedParameter", "inout")
CONNECTOR = Rule(
    "5.2.1 Connectors",
    {**_BASE, "name": Attr(required=True), "kind": Attr(_one_of(*KINDS), True)},
    [
        Particle(TYPE_CHOICE, 0, 1),
        _one(q("ssd", "ConnectorGeometry"), CONNECTOR_GEOMETRY),
        _annotations("ssd"),
    ],
)
CONNECTORS = Rule("5.2.1 Connectors", children=[_one(q("ssd", "Connector"), CONNECTOR, 1, None)])
ELEMENT_GEOMETRY = Rule(
    "5.2.2 ElementGeometry",
    {
        **_BOX,
        "rotation": Attr(_double),
        "iconSource": Attr(),
        "iconRotation": Attr(_double),
        "iconFlip": Attr(_boolean),
        "iconFixedAspectRatio": Attr(_boolean),
    },
)
PARAMETER_VALUES = Rule("5.2.3.1 ParameterValues", open=True)
PARAMETER_MAPPING = Rule(
    "5.2.3.2 ParameterMapping",
    {**_BASE, "type": Attr(), "source": Attr(), "sourceBase": _SOURCE_BASE},
    open=True,
)
PARAMETER_BINDING = Rule(
    "5.2.3 ParameterBindings",
    {**_BASE, "type": Attr(), "source": Attr(), "sourceBase": _SOURCE_BASE, "prefix": Attr()},
    [
        _one(q("ssd", "ParameterValues"), PARAMETER_VALUES),
        _one(q("ssd", "ParameterMapping"), PARAMETER_MAPPING),
        _annotations("ssd"),
    ],
)
PARAMETER_BINDINGS = Rule(
    "5.2.3 ParameterBindings",
    children=[_one(q("ssd", "ParameterBinding"), PARAMETER_BINDING, 1, None)],
)
_ELEMENT_NAME = {"name": Attr(_nonempty, True)}
_ELEMENT_CHILDREN = [
    _one(q("ssd", "Connectors"), CONNECTORS),
    _one(q("ssd", "ElementGeometry"), ELEMENT_GEOMETRY),
    _one(q("ssd", "ParameterBindings"), PARAMETER_BINDINGS),
]
COMPONENT = Rule(
    "5.4 Component",
    {
        **_BASE,
        **_ELEMENT_NAME,
        "type": Attr(),
        "source": Attr(required=True),
        "implementation": Attr(_one_of("any", "ModelExchange", "CoSimulation")),
    },
    [*_ELEMENT_CHILDREN, _annotations("ssd")],
)
SIGNAL_DICTIONARY_REFERENCE = Rule(
    "5.5 SignalDictionaryReference",
    {**_BASE, **_ELEMENT_NAME, "dictionary": Attr(required=True)},
    [*_ELEMENT_CHILDREN, _annotations("ssd")],
)
CONNECTION_GEOMETRY = Rule(
    "5.3.2.2 ConnectionGeometry",
    {"pointsX": Attr(_doubles, True), "pointsY": Attr(_doubles, True)},
)
CONNECTION = Rule(
    "5.3.2 Connections",
    {
        **_BASE,
        "startElement": Attr(),
        "startConnector": Attr(required=True),
        "endElement": Attr(),
        "endConnector": Attr(required=True),
        "suppressUnitConversion": Attr(_boolean),
    },
    [
        Particle(TRANSFORMATION_CHOICE, 0, 1),
        _one(q("ssd", "ConnectionGeometry"), CONNECTION_GEOMETRY),
        _annotations("ssd"),
    ],
)
CONNECTIONS = Rule(
    "5.3.2 Connections", children=[_one(q("ssd", "Connection"), CONNECTION, 1, None)]
)
SIGNAL_DICTIONARY = Rule(
    "5.3.3 SignalDictionaries",
    {**_BASE, "type": Attr(), "source": Attr(), "name": Attr(required=True)},
    open=True,
)
SIGNAL_DICTIONARIES = Rule(
    "5.3.3 SignalDictionaries",
    children=[_one(q("ssd", "SignalDictionary"), SIGNAL_DICTIONARY, 1, None)],
)
NOTE = Rule("5.3.5.1 Note", {**_BOX, "text": Attr(required=True)})
SYSTEM = Rule("5.3 System", {**_BASE, **_ELEMENT_NAME})
ELEMENTS = Rule(
    "5.3.1 Elements",
    children=[
        Particle(
            {
                q("ssd", "Component"): COMPONENT,
                q("ssd", "SignalDictionaryReference"): SIGNAL_DICTIONARY_REFERENCE,
                q("ssd", "System"): SYSTEM,
            },
            1,
            None,
        )
    ],
)
SYSTEM.children = [
    *_ELEMENT_CHILDREN,
    _one(q("ssd", "Elements"), ELEMENTS),
    _one(q("ssd", "Connections"), CONNECTIONS),
    _one(q("ssd", "SignalDictionaries"), SIGNAL_DICTIONARIES),
    _one(q("ssd", "SystemGeometry"), Rule("5.3.4 SystemGeometry", dict(_BOX))),
    _one(
        q("ssd", "GraphicalElements"),
        Rule("5.3.5 GraphicalElements", children=[_one(q("ssd", "Note"), NOTE, 1, None)]),
    ),
    _annotations("ssd"),
]
DEFAULT_EXPERIMENT = Rule(
    "5.1.1 Default Experiment",
    {"startTime": Attr(_double), "stopTime": Attr(_double)},
    [_annotations("ssd")],
)
SYSTEM_STRUCTURE_DESCRIPTION = Rule(
    "5.1 SystemStructureDescription",
    {"version": Attr(_version, True), "name": Attr(required=True), **_BASE, **_TOP},
    [
        _one(q("ssd", "System"), SYSTEM, 1),
        _one(q("ssd", "Enumerations"), ENUMERATIONS),
        _one(q("ssd", "Units"), UNITS),
        _one(q("ssd", "DefaultExperiment"), DEFAULT_EXPERIMENT),
        _annotations("ssd"),
    ],
)

#: The root element of each SSP file format, and its rule.
ROOTS = {
    "ssd": (q("ssd", "SystemStructureDescription"), SYSTEM_STRUCTURE_DESCRIPTION),
    "ssv": (q("ssv", "ParameterSet"), PARAMETER_SET),
}


# -- the walk -----------------------------------------------------------------------------------


def check_structure(root: etree._Element, where: str, kind: str = "ssd") -> list[DiagramError]:
    """Every structural mistake of the document ``root`` (``kind`` ``"ssd"`` or ``"ssv"``).

    ``where`` is ``file.ssp:member``; each mistake is located at its line.
    """
    tag, rule = ROOTS[kind]
    found: list[DiagramError] = []
    if root.tag != tag:
        found.append(
            problem(
                f"{where}:{root.sourceline}",
                f"the root element is {short(root.tag)}; it must be {short(tag)}",
                rule.section,
            )
        )
        return found
    _check(root, rule, where, found)
    return found


def _check(element: etree._Element, rule: Rule, where: str, found: list[DiagramError]) -> None:
    at = f"{where}:{element.sourceline}"
    name = short(element.tag)
    for attribute, value in element.attrib.items():
        spec = rule.attributes.get(attribute)
        if spec is None:
            found.append(problem(at, f"{name} has no attribute {short(attribute)!r}", rule.section))
            continue
        wrong = spec.check(value)
        if wrong:
            found.append(problem(at, f"{name} {attribute}={value!r} must be {wrong}", rule.section))
    for attribute, spec in rule.attributes.items():
        if spec.required and attribute not in element.attrib:
            found.append(problem(at, f"{name} needs the attribute {attribute!r}", rule.section))
    if rule.open:
        if element.tag == q("ssd", "ParameterValues"):
            _check_parameter_values(element, where, found)
        return
    if (element.text or "").strip():
        found.append(problem(at, f"{name} holds text; it may hold elements only", rule.section))
    children = [c for c in element if isinstance(c.tag, str)]
    for child in children:
        if (child.tail or "").strip():
            found.append(problem(at, f"{name} holds text; it may hold elements only", rule.section))
            break
    _check_sequence(element, children, rule, where, found)


def _check_sequence(
    element: etree._Element,
    children: list[etree._Element],
    rule: Rule,
    where: str,
    found: list[DiagramError],
) -> None:
    """Match ``children`` against the rule's sequence, particle by particle, greedily."""
    name = short(element.tag)
    position = 0
    for particle in rule.children:
        count = 0
        while (
            position < len(children)
            and children[position].tag in particle.choices
            and (particle.high is None or count < particle.high)
        ):
            child = children[position]
            _check(child, particle.choices[child.tag], where, found)
            position += 1
            count += 1
        if count < particle.low:
            wanted = " or ".join(short(t) for t in particle.choices)
            found.append(
                problem(
                    f"{where}:{element.sourceline}",
                    f"{name} needs a child element {wanted}",
                    rule.section,
                )
            )
    for child in children[position:]:
        allowed = [short(t) for p in rule.children for t in p.choices]
        expected = f"; {name} may hold {', '.join(allowed)}, in that order" if allowed else ""
        if child.tag in {t for p in rule.children for t in p.choices}:
            expected = (
                f"; it is out of order or repeated ({name} holds {', '.join(allowed)}, "
                "in that order)"
            )
        found.append(
            problem(
                f"{where}:{child.sourceline}",
                f"{short(child.tag)} is not allowed here{expected}",
                rule.section,
            )
        )


def _check_parameter_values(element: etree._Element, where: str, found: list[DiagramError]) -> None:
    """Inline parameter values: exactly one ssv:ParameterSet for the default type (5.2.3.1)."""
    binding = element.getparent()
    kind = binding.get("type", PARAMETER_SET_TYPE) if binding is not None else PARAMETER_SET_TYPE
    if kind != PARAMETER_SET_TYPE:
        return  # another MIME type: its layered standard defines the content
    children = [c for c in element if isinstance(c.tag, str)]
    section = "5.2.3.1 ParameterValues"
    if len(children) != 1 or children[0].tag != q("ssv", "ParameterSet"):
        got = ", ".join(short(c.tag) for c in children) or "nothing"
        found.append(
            problem(
                f"{where}:{element.sourceline}",
                f"ssd:ParameterValues must hold one ssv:ParameterSet; it holds {got}",
                section,
            )
        )
        return
    _check(children[0], PARAMETER_SET, where, found)
