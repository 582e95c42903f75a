"""The SSP 1.0 rules between elements: names, references, allowed connections, archive sources.

:mod:`fmu.ssp.schema` checks each element on its own; these rules need several:

* element names are unique within their system, connector names within their
  element, parameter names within their parameter set, ids within the file
  (5.2, 5.2.1, 6.2, 4.1);
* a connection's ends exist: ``startElement``/``endElement`` name an element of
  the system (or, absent, the system itself) and the connector is one of its
  connectors (5.3.2);
* the pair of connector kinds and owners is one of the allowed connections,
  and no input (of an element) is driven by two connections (5.3.2.1);
* a component's ``type`` is a defined MIME type, its ``source`` a relative URI
  of a file in the package (5.4); a parameter binding has a ``source`` in the
  package or inline ParameterValues, not both (5.2.3);
* every unit and enumeration a file uses is defined in it (5.1, 6.1).

The content of an ``ssc:Annotation`` is another tool's XML (``xs:any``, 4.2):
its elements and attributes are not SSP's, so no rule looks into it (ecos keeps
a scenario there whose elements repeat ``id`` attributes).

Run on a document that passed the structure check.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from urllib.parse import unquote, urlsplit

from lxml import etree

from blocks.errors import DiagramError
from fmu.ssp.errors import problem
from fmu.ssp.namespaces import FMU_TYPE, SSD_TYPE, SSP_TYPE, q, short

#: The allowed connections of SSP 1.0, 5.3.2.1: (source owner, kind) -> (destination owner, kind).
ALLOWED = frozenset(
    {
        (("system", "parameter"), ("system", "calculatedParameter")),
        (("system", "parameter"), ("system", "output")),
        (("system", "input"), ("system", "output")),
        (("system", "parameter"), ("element", "parameter")),
        (("system", "parameter"), ("element", "input")),
        (("system", "parameter"), ("element", "inout")),
        (("system", "input"), ("element", "input")),
        (("system", "input"), ("element", "inout")),
        (("element", "calculatedParameter"), ("element", "parameter")),
        (("element", "calculatedParameter"), ("element", "input")),
        (("element", "calculatedParameter"), ("element", "inout")),
        (("element", "output"), ("element", "input")),
        (("element", "output"), ("element", "inout")),
        (("element", "inout"), ("element", "input")),
        (("element", "calculatedParameter"), ("system", "calculatedParameter")),
        (("element", "calculatedParameter"), ("system", "output")),
        (("element", "output"), ("system", "output")),
        (("element", "inout"), ("system", "output")),
    }
)
#: Kinds that take at most one inbound connection, by owner (5.3.2.1).
_SINGLE_INBOUND = {
    "element": {"input", "inout", "parameter"},
    "system": {"output", "calculatedParameter"},
}
COMPONENT_TYPES = (FMU_TYPE, SSD_TYPE, SSP_TYPE)

_CONNECTIONS = "5.3.2 Connections"
_ALLOWED = "5.3.2.1 Allowed connections"


def check_references(
    root: etree._Element, where: str, files: Iterable[str], base: str = ""
) -> list[DiagramError]:
    """Every mistake between the elements of the SSD ``root`` (see the module docstring).

    ``files`` are the package's members; ``base`` is the folder of the SSD in
    the package (``""`` at its root), against which relative sources resolve.
    """
    found: list[DiagramError] = []
    members = frozenset(files)
    _unique_ids(root, where, found)
    units = _names(
        root.find(q("ssd", "Units")), q("ssc", "Unit"), where, "unit", "4.4.2 Units", found
    )
    enums = _names(
        root.find(q("ssd", "Enumerations")),
        q("ssc", "Enumeration"),
        where,
        "enumeration",
        "4.4.1 Enumerations",
        found,
    )
    _defined_types(root, units, enums, where, found)
    for system in outside_annotations(root, q("ssd", "System")):
        _check_system(system, where, members, base, found)
    for binding in outside_annotations(root, q("ssd", "ParameterBinding")):
        _check_binding(binding, where, members, base, found)
    for parameter_set in outside_annotations(root, q("ssv", "ParameterSet")):
        found.extend(check_parameter_set(parameter_set, where))
    return found


def outside_annotations(root: etree._Element, tag: str | None = None) -> Iterator[etree._Element]:
    """The elements of ``root`` (of ``tag``, if given) in document order, ``root`` included,
    not looking into the content of an ``ssc:Annotation``: another tool's XML (4.2)."""
    annotation = q("ssc", "Annotation")
    pending = [root]
    while pending:
        element = pending.pop()
        if not isinstance(element.tag, str):  # a comment or a processing instruction
            continue
        if tag is None or element.tag == tag:
            yield element
        if element.tag != annotation:
            pending.extend(reversed(element))


def check_parameter_set(parameter_set: etree._Element, where: str) -> list[DiagramError]:
    """Unique parameter names, defined units and enumerations of one ssv:ParameterSet (6.1, 6.2)."""
    found: list[DiagramError] = []
    units = _names(
        parameter_set.find(q("ssv", "Units")), q("ssc", "Unit"), where, "unit", "4.4.2 Units", found
    )
    seen: dict[str, int] = {}
    for parameter in outside_annotations(parameter_set, q("ssv", "Parameter")):
        name = parameter.get("name", "")
        if name in seen:
            found.append(
                problem(
                    f"{where}:{parameter.sourceline}",
                    f"ssv:Parameter {name!r} is given twice in parameter set "
                    f"{parameter_set.get('name')!r} (first at line {seen[name]})",
                    "6.2 Parameters",
                )
            )
        seen.setdefault(name, parameter.sourceline)
        real = parameter.find(q("ssv", "Real"))
        unit = real.get("unit") if real is not None else None
        if unit is not None and unit not in units:
            found.append(
                problem(
                    f"{where}:{real.sourceline}",
                    f"ssv:Real unit {unit!r} of parameter {name!r} is not defined in the "
                    "parameter set's ssv:Units",
                    "6.1 ParameterSet",
                )
            )
    return found


def _unique_ids(root: etree._Element, where: str, found: list[DiagramError]) -> None:
    seen: dict[str, int] = {}
    for element in outside_annotations(root):
        if "id" not in element.attrib:
            continue
        value = element.get("id")
        if value in seen:
            found.append(
                problem(
                    f"{where}:{element.sourceline}",
                    f"id {value!r} is used twice in the file (first at line {seen[value]})",
                    "4.1 Common Attributes",
                )
            )
        seen.setdefault(value, element.sourceline)


def _names(
    container: etree._Element | None,
    tag: str,
    where: str,
    what: str,
    section: str,
    found: list[DiagramError],
) -> set[str]:
    """The names defined under ``container`` (units, enumerations); a duplicate is a mistake."""
    names: set[str] = set()
    if container is None:
        return names
    for element in container.iterchildren(tag):
        name = element.get("name", "")
        if name in names:
            found.append(
                problem(
                    f"{where}:{element.sourceline}", f"{what} {name!r} is defined twice", section
                )
            )
        names.add(name)
    return names


def _defined_types(
    root: etree._Element, units: set[str], enums: set[str], where: str, found: list[DiagramError]
) -> None:
    """Units and enumerations a connector uses are defined in the SSD (5.1)."""
    for connector in outside_annotations(root, q("ssd", "Connector")):
        real = connector.find(q("ssc", "Real"))
        if real is not None and real.get("unit") is not None and real.get("unit") not in units:
            found.append(
                problem(
                    f"{where}:{real.sourceline}",
                    f"unit {real.get('unit')!r} of connector {connector.get('name')!r} is not "
                    "defined in ssd:Units",
                    "5.1 SystemStructureDescription",
                )
            )
        enum = connector.find(q("ssc", "Enumeration"))
        if enum is not None and enum.get("name") not in enums:
            found.append(
                problem(
                    f"{where}:{enum.sourceline}",
                    f"enumeration {enum.get('name')!r} of connector {connector.get('name')!r} is "
                    "not defined in ssd:Enumerations",
                    "5.1 SystemStructureDescription",
                )
            )


def connectors_of(element: etree._Element) -> dict[str, etree._Element]:
    """The ssd:Connector elements of a component or system, by name (the first of a name)."""
    found: dict[str, etree._Element] = {}
    holder = element.find(q("ssd", "Connectors"))
    if holder is not None:
        for connector in holder.iterchildren(q("ssd", "Connector")):
            found.setdefault(connector.get("name", ""), connector)
    return found


def _check_system(
    system: etree._Element,
    where: str,
    members: frozenset[str],
    base: str,
    found: list[DiagramError],
) -> None:
    elements: dict[str, etree._Element] = {}
    holder = system.find(q("ssd", "Elements"))
    for element in holder.iterchildren() if holder is not None else ():
        if not isinstance(element.tag, str):
            continue
        name = element.get("name", "")
        if name in elements:
            found.append(
                problem(
                    f"{where}:{element.sourceline}",
                    f"{short(element.tag)} name {name!r} is used twice in system "
                    f"{system.get('name')!r} (first at line {elements[name].sourceline})",
                    "5.2 Common Model Element Type",
                )
            )
            continue
        elements[name] = element
    for element in [system, *elements.values()]:
        _unique_connectors(element, where, found)
    for component in elements.values():
        if component.tag == q("ssd", "Component"):
            _check_component(component, where, members, base, found)
    _check_connections(system, elements, where, found)


def _unique_connectors(element: etree._Element, where: str, found: list[DiagramError]) -> None:
    holder = element.find(q("ssd", "Connectors"))
    seen: dict[str, int] = {}
    for connector in holder.iterchildren(q("ssd", "Connector")) if holder is not None else ():
        name = connector.get("name", "")
        if name in seen:
            found.append(
                problem(
                    f"{where}:{connector.sourceline}",
                    f"connector {name!r} is declared twice on {short(element.tag)} "
                    f"{element.get('name')!r} (first at line {seen[name]})",
                    "5.2.1 Connectors",
                )
            )
        seen.setdefault(name, connector.sourceline)


def _check_component(
    component: etree._Element,
    where: str,
    members: frozenset[str],
    base: str,
    found: list[DiagramError],
) -> None:
    at = f"{where}:{component.sourceline}"
    name = component.get("name")
    kind = component.get("type", FMU_TYPE)
    if kind not in COMPONENT_TYPES:
        found.append(
            problem(
                at,
                f"ssd:Component {name!r} type {kind!r} is not a component type; SSP 1.0 defines "
                + ", ".join(COMPONENT_TYPES),
                "5.4 Component",
            )
        )
    source = component.get("source", "")
    if source.startswith("#"):
        return  # a same-document reference to a system by id: not a package file
    problem_text = source_problem(source, members, base)
    if problem_text:
        found.append(problem(at, f"ssd:Component {name!r} source {problem_text}", "5.4 Component"))


def source_problem(source: str, members: frozenset[str], base: str = "") -> str | None:
    """Why ``source`` is not a relative URI of a file in the package, or None if it is one."""
    parts = urlsplit(source)
    if not source:
        return "is empty"
    if parts.scheme or parts.netloc or source.startswith("/"):
        return f"{source!r} is not a relative URI; a packaged file must be referenced by one"
    path = unquote(parts.path)
    resolved = resolve(path, base)
    if resolved is None:
        return f"{source!r} points outside the package"
    if resolved not in members:
        return f"{source!r} is not in the package (no member {resolved!r})"
    return None


def resolve(path: str, base: str = "") -> str | None:
    """The package member of relative ``path`` seen from folder ``base``; None if it leaves it."""
    parts = [p for p in (base.strip("/") + "/" + path).split("/") if p and p != "."]
    out: list[str] = []
    for part in parts:
        if part == "..":
            if not out:
                return None
            out.pop()
        else:
            out.append(part)
    return "/".join(out)


def _check_binding(
    binding: etree._Element,
    where: str,
    members: frozenset[str],
    base: str,
    found: list[DiagramError],
) -> None:
    at = f"{where}:{binding.sourceline}"
    section = "5.2.3 ParameterBindings"
    source = binding.get("source")
    inline = binding.find(q("ssd", "ParameterValues"))
    if source is None and inline is None:
        found.append(
            problem(
                at, "ssd:ParameterBinding has neither a source nor ssd:ParameterValues", section
            )
        )
    elif source is not None and inline is not None:
        found.append(
            problem(at, "ssd:ParameterBinding has a source and ssd:ParameterValues too", section)
        )
    elif source is not None and binding.get("sourceBase", "SSD") == "SSD":
        text = source_problem(source, members, base)
        if text:
            found.append(problem(at, f"ssd:ParameterBinding source {text}", section))
    mapping = binding.find(q("ssd", "ParameterMapping"))
    if mapping is not None and mapping.get("source") is not None and len(mapping):
        found.append(
            problem(
                f"{where}:{mapping.sourceline}",
                "ssd:ParameterMapping has a source and inline content too",
                "5.2.3.2 ParameterMapping",
            )
        )


def _check_connections(
    system: etree._Element,
    elements: dict[str, etree._Element],
    where: str,
    found: list[DiagramError],
) -> None:
    holder = system.find(q("ssd", "Connections"))
    inbound: dict[tuple[str | None, str], int] = {}
    own = connectors_of(system)
    for connection in holder.iterchildren(q("ssd", "Connection")) if holder is not None else ():
        at = f"{where}:{connection.sourceline}"
        ends = []
        for side in ("start", "end"):
            end = _end(connection, side, system, elements, own, at, found)
            if end is None:
                break
            ends.append(end)
        if len(ends) != 2:
            continue
        (s_owner, s_kind, s_key), (e_owner, e_kind, e_key) = ends
        if ((s_owner, s_kind), (e_owner, e_kind)) in ALLOWED:
            target, owner, kind = e_key, e_owner, e_kind
        elif ((e_owner, e_kind), (s_owner, s_kind)) in ALLOWED:
            target, owner, kind = s_key, s_owner, s_kind
        else:
            found.append(
                problem(
                    at,
                    f"ssd:Connection from {_label(s_key, s_kind)} to {_label(e_key, e_kind)} is "
                    "not "
                    f"an allowed connection ({s_owner} {s_kind} with {e_owner} {e_kind})",
                    _ALLOWED,
                )
            )
            continue
        if kind in _SINGLE_INBOUND[owner]:
            if target in inbound:
                found.append(
                    problem(
                        at,
                        f"ssd:Connection drives {_label(target, kind)} a second time (first at "
                        f"line {inbound[target]}); an input takes one connection",
                        _ALLOWED,
                    )
                )
            inbound.setdefault(target, connection.sourceline)


def _end(
    connection: etree._Element,
    side: str,
    system: etree._Element,
    elements: dict[str, etree._Element],
    own: dict[str, etree._Element],
    at: str,
    found: list[DiagramError],
) -> tuple[str, str, tuple[str | None, str]] | None:
    """``(owner, kind, (element, connector))`` of one end of a connection; None if it is wrong."""
    element_name = connection.get(f"{side}Element")
    connector_name = connection.get(f"{side}Connector", "")
    if element_name is None:
        connector = own.get(connector_name)
        if connector is None:
            found.append(
                problem(
                    at,
                    f"ssd:Connection {side}Connector {connector_name!r} is not a connector of "
                    f"system {system.get('name')!r} (no {side}Element given)",
                    _CONNECTIONS,
                )
            )
            return None
        return "system", connector.get("kind", ""), (None, connector_name)
    element = elements.get(element_name)
    if element is None:
        known = ", ".join(sorted(elements)) or "none"
        found.append(
            problem(
                at,
                f"ssd:Connection {side}Element {element_name!r} is not an element of system "
                f"{system.get('name')!r} (its elements: {known})",
                _CONNECTIONS,
            )
        )
        return None
    connector = connectors_of(element).get(connector_name)
    if connector is None:
        found.append(
            problem(
                at,
                f"ssd:Connection {side}Connector {connector_name!r} is not a connector of "
                f"{_kind_of(element)} {element_name!r}",
                _CONNECTIONS,
            )
        )
        return None
    return "element", connector.get("kind", ""), (element_name, connector_name)


def _kind_of(element: etree._Element) -> str:
    return {"Component": "component", "System": "system"}.get(
        etree.QName(element).localname, "signal dictionary reference"
    )


def _label(key: tuple[str | None, str], kind: str) -> str:
    element, connector = key
    where = f"{element}.{connector}" if element else connector
    return f"{kind} {where}"
