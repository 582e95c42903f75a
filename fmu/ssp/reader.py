"""Reading an SSP package into a :class:`~fmu.ssp.model.SystemStructure`, every rule checked first.

:func:`read_package` opens the archive safely (:mod:`fmu.ssp.archive`), parses
``SystemStructure.ssd`` without DTDs or entities (:mod:`fmu.ssp.safe_xml`),
checks the SSP 1.0 structure (:mod:`fmu.ssp.schema`) and the rules between
elements (:mod:`fmu.ssp.references`), and reports all the mistakes found at
once. Only then is the model built: the system, and the systems nested in it
(their own connectors, their elements, the connections written in them). What
is valid SSP 1.0 but beyond what blocks imports (signal dictionaries,
connection transformations, parameter mappings, components that are not FMUs)
is refused with a message saying so.
"""

from __future__ import annotations

from dataclasses import dataclass

from lxml import etree

from blocks.errors import DiagramError
from fmu.ssp.archive import Package, open_package
from fmu.ssp.errors import SSPFileError, fail
from fmu.ssp.model import (
    BASE_UNITS,
    Component,
    Connection,
    Connector,
    Parameter,
    RecordedSignal,
    System,
    SystemStructure,
    Unit,
)
from fmu.ssp.namespaces import (
    BLOCKS,
    DEFAULT_SSD,
    FMU_TYPE,
    PARAMETER_SET_TYPE,
    RECORD_ANNOTATION,
    SSC,
    SSV,
    q,
    short,
)
from fmu.ssp.references import (
    ALLOWED,
    check_parameter_set,
    check_references,
    connectors_of,
    resolve,
)
from fmu.ssp.safe_xml import MAX_XML_BYTES, parse_xml
from fmu.ssp.schema import check_structure

_SSD_RULE = "5 System Structure Description"
_SSV_RULE = "6 System Structure Parameter Values"
_NOT_SUPPORTED = "blocks does not import"


@dataclass
class ReadPackage:
    """A checked package and the system its default SSD describes."""

    package: Package
    structure: SystemStructure


def read_package(path: str) -> ReadPackage:
    """The checked package at ``path`` and its system; SSPFileError listing every mistake."""
    package = open_package(path)
    where = package.where(DEFAULT_SSD)
    root = parse_xml(package.read(DEFAULT_SSD, MAX_XML_BYTES), where, _SSD_RULE)
    check_document(root, package)
    return ReadPackage(package, _Builder(package, where).structure(root))


def check_document(root: etree._Element, package: Package) -> None:
    """Raise SSPFileError with every SSP 1.0 mistake of the default SSD ``root`` of ``package``."""
    where = package.where(DEFAULT_SSD)
    found = check_structure(root, where, "ssd")
    if not found:
        found = check_references(root, where, package.files)
    if found:
        raise SSPFileError(found)


class _Builder:
    """Turns a checked SSD into the model; refuses what blocks does not import."""

    def __init__(self, package: Package, where: str) -> None:
        self.package = package
        self.where = where

    def at(self, element: etree._Element) -> str:
        return f"{self.where}:{element.sourceline}"

    def unsupported(self, element: etree._Element, what: str) -> SSPFileError:
        return fail(self.at(element), f"{_NOT_SUPPORTED} {what}")

    def structure(self, root: etree._Element) -> SystemStructure:
        system = root.find(q("ssd", "System"))
        experiment = root.find(q("ssd", "DefaultExperiment"))
        result = SystemStructure(
            name=root.get("name", ""),
            system=system.get("name", ""),
            description=root.get("description", ""),
            generation_tool=root.get("generationTool", ""),
            units=self.units(root.find(q("ssd", "Units"))),
            start_time=_float(experiment, "startTime"),
            stop_time=_float(experiment, "stopTime"),
            recorded=self.recorded(root),
        )
        self.fill(system, result)
        return result

    def fill(self, system: etree._Element, level: System | SystemStructure) -> None:
        """Read the elements, connections and bindings of the ssd:System ``system`` into
        ``level``, the systems nested in it too."""
        dictionaries = system.find(q("ssd", "SignalDictionaries"))
        if dictionaries is not None:
            raise self.unsupported(dictionaries, "signal dictionaries (ssd:SignalDictionaries)")
        holder = system.find(q("ssd", "Elements"))
        for element in holder.iterchildren() if holder is not None else ():
            if not isinstance(element.tag, str):
                continue
            if element.tag == q("ssd", "System"):
                level.systems.append(self.nested(element))
            else:
                level.components.append(self.component(element))
        level.connections = self.connections(system, level)
        self.system_bindings(system, level)

    def nested(self, element: etree._Element) -> System:
        """A system nested in another: its own connectors and what it holds."""
        nested = System(
            element.get("name"),
            connectors=[
                Connector(c.get("name"), c.get("kind"), *_type_of(c), line=c.sourceline)
                for c in connectors_of(element).values()
            ],
            description=element.get("description", ""),
            line=element.sourceline,
        )
        for connector in nested.connectors:
            if connector.kind not in ("input", "output"):
                raise self.unsupported(
                    element,
                    f"a {connector.kind} connector of a nested system ({nested.name!r}: "
                    f"{connector.name!r}); its inputs and outputs only",
                )
        self.fill(element, nested)
        return nested

    def units(self, holder: etree._Element | None) -> dict[str, Unit]:
        units: dict[str, Unit] = {}
        for unit in holder.iterchildren(q("ssc", "Unit")) if holder is not None else ():
            base = unit.find(q("ssc", "BaseUnit"))
            units[unit.get("name")] = Unit(
                unit.get("name"),
                tuple(int(base.get(k, "0")) for k in BASE_UNITS),
                float(base.get("factor", "1")),
                float(base.get("offset", "0")),
            )
        return units

    def recorded(self, root: etree._Element) -> list[RecordedSignal] | None:
        """The signals blocks's record annotation lists; None without one."""
        holder = root.find(q("ssd", "Annotations"))
        for annotation in holder.iterchildren(q("ssc", "Annotation")) if holder is not None else ():
            if annotation.get("type") != RECORD_ANNOTATION:
                continue
            record = annotation.find(f"{{{BLOCKS}}}Record")
            if record is None:
                raise fail(self.at(annotation), f"annotation {RECORD_ANNOTATION} holds no Record")
            signals = []
            for signal in record.iterchildren(f"{{{BLOCKS}}}Signal"):
                element, connector = signal.get("element"), signal.get("connector")
                if not element or not connector:
                    raise fail(self.at(signal), "a recorded Signal needs element and connector")
                signals.append(RecordedSignal(element, connector, signal.sourceline))
            return signals
        return None

    def component(self, element: etree._Element) -> Component:
        name = element.get("name")
        if element.tag != q("ssd", "Component"):
            raise self.unsupported(element, f"{short(element.tag)} {name!r}")
        kind = element.get("type", FMU_TYPE)
        if kind != FMU_TYPE:
            raise self.unsupported(element, f"component {name!r} of type {kind} (FMUs only)")
        connectors = [
            Connector(
                c.get("name"),
                c.get("kind"),
                *_type_of(c),
                line=c.sourceline,
            )
            for c in connectors_of(element).values()
        ]
        component = Component(
            name=name,
            source=element.get("source"),
            connectors=connectors,
            implementation=element.get("implementation", "any"),
            description=element.get("description", ""),
            line=element.sourceline,
        )
        for values in self.bindings(element, prefix=""):
            component.parameters.extend(values)
        return component

    def bindings(self, element: etree._Element, prefix: str) -> list[list[Parameter]]:
        """The parameter sets bound to ``element``, in order, names prefixed (5.2.3)."""
        sets = []
        holder = element.find(q("ssd", "ParameterBindings"))
        for binding in (
            holder.iterchildren(q("ssd", "ParameterBinding")) if holder is not None else ()
        ):
            kind = binding.get("type", PARAMETER_SET_TYPE)
            if kind != PARAMETER_SET_TYPE:
                raise self.unsupported(binding, f"parameter bindings of type {kind}")
            mapping = binding.find(q("ssd", "ParameterMapping"))
            if mapping is not None:
                raise self.unsupported(mapping, "parameter mappings (ssd:ParameterMapping)")
            if binding.get("source") is not None:
                parameter_set, where = self.external_set(binding)
            else:
                parameter_set = binding.find(q("ssd", "ParameterValues"))[0]
                where = self.where
            names = binding.get("prefix", "")
            sets.append(
                [
                    _parameter(p, prefix + names, where)
                    for p in parameter_set.iter(q("ssv", "Parameter"))
                ]
            )
        return sets

    def external_set(self, binding: etree._Element) -> tuple[etree._Element, str]:
        """The ssv:ParameterSet of a binding's source file in the package, parsed and checked."""
        if binding.get("sourceBase", "SSD") != "SSD":
            raise self.unsupported(binding, "parameter sources inside a component (sourceBase)")
        member = resolve(binding.get("source"), "")
        where = self.package.where(member)
        root = parse_xml(self.package.read(member, MAX_XML_BYTES), where, _SSV_RULE)
        found: list[DiagramError] = check_structure(root, where, "ssv")
        if not found:
            found = check_parameter_set(root, where)
        if found:
            raise SSPFileError(found)
        return root, where

    def connections(
        self, system: etree._Element, level: System | SystemStructure
    ) -> list[Connection]:
        holder = system.find(q("ssd", "Connections"))
        connections = []
        for connection in holder.iterchildren(q("ssd", "Connection")) if holder is not None else ():
            connections.append(self.connection(connection, level))
        return connections

    def connection(self, element: etree._Element, level: System | SystemStructure) -> Connection:
        """One connection, in data-flow order; an end without an element is ``level``'s own
        connector (``""``)."""
        start = element.get("startElement") or "", element.get("startConnector")
        end = element.get("endElement") or "", element.get("endConnector")
        if isinstance(level, SystemStructure) and not (start[0] and end[0]):
            raise self.unsupported(
                element, "connections to the own connectors of the SSD's system (the outermost)"
            )
        transformation = next(
            (c for c in element if isinstance(c.tag, str) and "Transformation" in c.tag), None
        )
        if transformation is not None:
            raise self.unsupported(
                element, f"connection transformations ({short(transformation.tag)})"
            )
        a, b = _connector(level, *start), _connector(level, *end)
        owner_a, owner_b = (
            ("element" if start[0] else "system"),
            ("element" if end[0] else "system"),
        )
        if ((owner_a, a.kind), (owner_b, b.kind)) in ALLOWED:
            (src, s, s_owner), (dst, d, d_owner) = (start, a, owner_a), (end, b, owner_b)
        else:
            (src, s, s_owner), (dst, d, d_owner) = (end, b, owner_b), (start, a, owner_a)
        into = d.kind == ("input" if d_owner == "element" else "output")
        out_of = s.kind in (
            ("output", "calculatedParameter") if s_owner == "element" else ("input",)
        )
        if not (into and out_of):
            raise self.unsupported(
                element,
                f"a connection from a {s_owner} {s.kind} to a {d_owner} {d.kind} connector "
                "(outputs to inputs only)",
            )
        if s_owner == d_owner == "system":
            raise self.unsupported(
                element,
                f"a connection from an input of nested system {level.name!r} straight to one of "
                f"its outputs ({src[1]} -> {dst[1]})",
            )
        suppress = element.get("suppressUnitConversion", "false") in ("true", "1")
        if s.unit and d.unit and s.unit != d.unit and not suppress:
            raise self.unsupported(
                element,
                f"unit conversion on a connection ({_end_text(*src)} in {s.unit} to "
                f'{_end_text(*dst)} in {d.unit}); set suppressUnitConversion="true" to pass '
                "the value as it is",
            )
        return Connection(src[0], src[1], dst[0], dst[1], element.sourceline)

    def system_bindings(self, system: etree._Element, level: System | SystemStructure) -> None:
        """Values bound at the system (``element.variable``), over the components' own (5.2.3);
        a value for an element of a nested system (``inner.element.variable``) goes on to it."""
        for values in self.bindings(system, prefix=""):
            for parameter in values:
                _bind(level, parameter)


def _connector(level: System | SystemStructure, element: str, name: str) -> Connector:
    """The connector ``name`` of ``element`` of ``level`` (a component or a nested system),
    or of ``level`` itself for ``""``; the checks made sure it is there."""
    if not element:
        return level.connector(name)
    owners = [*level.components, *level.systems]
    return next(o for o in owners if o.name == element).connector(name)


def _end_text(element: str, connector: str) -> str:
    return f"{element}.{connector}" if element else connector


def _bind(level: System | SystemStructure, parameter: Parameter) -> None:
    """Give the value ``element.variable`` of a system's binding to the element of ``level``
    it names (the longest name that fits): a component takes it, a nested system passes
    ``variable`` on to its own elements. A value no element has is ignored (5.2.3)."""
    owners = [*level.components, *level.systems]
    owner = max(
        (o for o in owners if parameter.name.startswith(o.name + ".")),
        key=lambda o: len(o.name),
        default=None,
    )
    if owner is None:
        return
    local = Parameter(
        parameter.name[len(owner.name) + 1 :],
        parameter.type,
        parameter.value,
        parameter.unit,
        parameter.line,
    )
    if isinstance(owner, System):
        _bind(owner, local)
    else:
        owner.parameters.append(local)


def _type_of(connector: etree._Element) -> tuple[str | None, str | None]:
    """The connector's type element name and unit, (None, None) when it has none."""
    for child in connector:
        if isinstance(child.tag, str) and etree.QName(child).namespace == SSC:
            return etree.QName(child).localname, child.get("unit")
    return None, None


def _float(element: etree._Element | None, attribute: str) -> float | None:
    if element is None or element.get(attribute) is None:
        return None
    return float(element.get(attribute))


def _parameter(element: etree._Element, prefix: str, where: str) -> Parameter:
    """One ssv:Parameter as a typed value."""
    value = next(c for c in element if isinstance(c.tag, str) and etree.QName(c).namespace == SSV)
    kind = etree.QName(value).localname
    text = value.get("value")
    name = prefix + element.get("name")
    if kind == "Real":
        converted: float | int | bool | str = float(text)
    elif kind == "Integer":
        converted = int(text)
    elif kind == "Boolean":
        converted = text.strip() in ("true", "1")
    elif kind == "String":
        converted = text
    else:
        raise fail(
            f"{where}:{value.sourceline}",
            f"{_NOT_SUPPORTED} {kind} parameter values (parameter {name!r})",
        )
    return Parameter(name, kind, converted, value.get("unit"), element.sourceline)
