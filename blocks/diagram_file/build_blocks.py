"""The ``blocks`` section: each entry becomes an instance of its registered block type.

The registry (:func:`blocks.library.registry.describe`) gives each type's
constructor parameters with their annotations; unknown keys, missing required
parameters and values the constructor refuses are reported at their lines.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from blocks.diagram_file.annotations import Annotations, constructor_annotations, in_folder
from blocks.diagram_file.hints import similar
from blocks.diagram_file.limits import MAX_WIDTH
from blocks.diagram_file.problems import Problems
from blocks.diagram_file.subsystems import Scope, build_subsystem
from blocks.diagram_file.values import Reader, ValueProblem
from blocks.diagram_file.wiring import Place
from blocks.engine.block import Block, unknown_parameter
from blocks.engine.diagram import Diagram
from blocks.engine.scoped_names import join
from blocks.errors import BlocksError, DiagramError, SampleTimeError

if TYPE_CHECKING:
    from blocks.library.registry import BlockTypeInfo, ParameterInfo

#: The block type of a subsystem (a body of blocks of its own: ``blocks.diagram_file.subsystems``).
SUBSYSTEM = "subsystem"

#: What other tools call a block type (Simulink, bdsim, python-control), by the block type
#: here that does it: ``type: state_space`` is answered with ``lti``. Aliases whose block
#: type is not installed are not offered.
ALIASES = {
    "pid": "pid",
    "pid_controller": "pid",
    "transfer_fcn": "transfer_fcn",
    "transferfcn": "transfer_fcn",
    "transfer_function": "transfer_fcn",
    "tf": "transfer_fcn",
    "derivative": "derivative",
    "filtered_derivative": "derivative",
    "state_space": "lti",
    "statespace": "lti",
    "ss": "lti",
    "integrator": "integrator",
    "discrete_integrator": "integrator",
    "product": "product",
    "multiply": "product",
    "lookup": "lookup_table",
    "lookup_table": "lookup_table",
    "1_d_lookup_table": "lookup_1d",
    "lookup1d": "lookup_1d",
    "1d_lookup": "lookup_1d",
    "1d_lookup_table": "lookup_1d",
    "math_function": "math",
    "mathfunction": "math",
    "trigonometric_function": "math",
    "sqrt": "math",
    "division": "divide",
    "discretetransferfcn": "discrete_transfer_fcn",
    "discrete_transfer_function": "discrete_transfer_fcn",
    "discrete_tf": "discrete_transfer_fcn",
    "fromfile": "from_file",
    "delay": "unit_delay",
    "unitdelay": "unit_delay",
    "zoh": "zero_order_hold",
    "saturate": "saturation",
    "limiter": "saturation",
    "add": "sum",
    "subtract": "sum",
    "scope": "recorder",
    "white_noise": "noise",
    "band_limited_white_noise": "noise",
    "random_number": "noise",
}


def build_blocks(
    blocks: dict[str, Any],
    reader: Reader,
    diagram: Diagram,
    problems: Problems,
    scope: Scope | None = None,
) -> None:
    """Add every block that can be built to ``diagram``; record the others' mistakes.

    ``scope`` is the body being read (the loader's): where subsystem blocks
    (``type: subsystem``) are read from, and where each block's place is kept.
    """
    from blocks.library.registry import block_types  # loads the library (and python-control)

    known_types = list(block_types())
    types: dict[str, _BlockType] = {}  # each type described once, not once per block
    for name, spec in blocks.items():
        if scope is not None:
            scope.loading.places[join(scope.path, name)] = Place(problems, name, spec)
        if spec.get("type") == SUBSYSTEM and scope is not None:
            block = build_subsystem(name, spec, scope)
        else:
            block = _build_one(name, spec, reader, problems, known_types, types)
        if block is not None and not _widths_within_cap(name, block, spec, problems):
            block = None
        if block is not None:
            try:
                diagram.add(name, block)
            except DiagramError as exc:
                problems.add(exc.message, ("blocks", name), key=True, block=name)


@dataclass(frozen=True)
class _BlockType:
    """What building a block of one type needs from the registry, read once per load."""

    info: BlockTypeInfo
    params: dict[str, ParameterInfo]
    annotations: dict[str, Annotations]


def _block_type(type_name: str, types: dict[str, _BlockType]) -> _BlockType:
    if type_name not in types:
        from blocks.library.registry import describe

        info = describe(type_name)
        params = {p.name: p for p in info.parameters}
        annotations = constructor_annotations(info.cls)
        for name in info.cls.folder_files & set(annotations):
            annotations[name] = in_folder(annotations[name])
        types[type_name] = _BlockType(info, params, annotations)
    return types[type_name]


def _build_one(
    name: str,
    spec: dict[str, Any],
    reader: Reader,
    problems: Problems,
    known_types: list[str],
    types: dict[str, _BlockType],
) -> Block | None:
    type_name = spec["type"]
    if type_name not in known_types:
        alias = ALIASES.get(type_name.casefold().replace("-", "_"))
        if alias in known_types:
            hint = f"; the block type that does it is {alias!r}"
        else:
            close = similar(type_name, [*known_types, SUBSYSTEM], n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
        problems.add(
            f"block {name!r}: unknown block type {type_name!r}{hint} (see `blocks list`)",
            ("blocks", name, "type"),
            block=name,
        )
        return None
    described = _block_type(type_name, types)
    info, params, annotations = described.info, described.params, described.annotations
    ok = True
    kwargs: dict[str, Any] = {}
    for key, raw in spec.items():
        if key == "type":
            continue
        if key not in params:
            problems.add(
                f"block {name!r}: {unknown_parameter(info.cls, key).message}",
                ("blocks", name, key),
                key=True,
                block=name,
            )
            ok = False
            continue
        try:
            kwargs[key] = reader.read(raw, annotations[key], ("blocks", name, key))
        except ValueProblem as exc:
            problems.add(
                exc.message and f"block {name!r} parameter {key!r}: {exc.message}",
                exc.path,
                block=name,
            )
            ok = False
    missing = [p for p in params.values() if p.required and p.name not in spec]
    for p in missing:
        doc = f" ({p.doc})" if p.doc else ""
        problems.add(
            f"block {name!r}: {type_name} needs the parameter {p.name!r}{doc}",
            ("blocks", name),
            key=True,
            block=name,
        )
        ok = False
    if not ok:
        return None
    try:
        return info.cls(**kwargs)
    except BlocksError as exc:
        message = getattr(exc, "message", str(exc))
        where = getattr(exc, "parameter", None)
        where = where if where in kwargs else _parameter_named(message, kwargs)
        if where is None and isinstance(exc, SampleTimeError) and "dt" in kwargs:
            where = "dt"
        path = ("blocks", name, where) if where else ("blocks", name)
        problems.add(f"block {name!r}: {message}", path, key=where is None, block=name)
    except Exception as exc:  # the constructor refused a value in its own way
        where = _parameter_named(str(exc), kwargs)
        if where is None and len(kwargs) == 1:  # one parameter given: it is the one refused
            where = next(iter(kwargs))
        path = ("blocks", name, where) if where else ("blocks", name)
        about = f" from its parameter {where!r}" if where else ""
        problems.add(
            f"block {name!r} ({type_name}) cannot be built{about}: {type(exc).__name__}: {exc}",
            path,
            key=where is None,
            block=name,
        )
    return None


def _widths_within_cap(name: str, block: Block, spec: dict[str, Any], problems: Problems) -> bool:
    """Whether every port of ``block`` is at most :data:`MAX_WIDTH` wide; reports those wider."""
    wide = [p for p in (*block.input_ports, *block.output_ports) if p.width > MAX_WIDTH]
    for port in wide:
        where = next((k for k in ("width", "widths", "inputs", "outputs") if k in spec), None)
        problems.add(
            f"block {name!r}: port {port.name!r} has width {port.width}, more than the cap "
            f"of {MAX_WIDTH}",
            ("blocks", name, where) if where else ("blocks", name),
            key=where is None,
            block=name,
            port=port.name,
        )
    return not wide


def _parameter_named(message: str, kwargs: dict[str, Any]) -> str | None:
    """The one given parameter that an error message names, if exactly one is named."""
    named = [k for k in kwargs if re.search(rf"(?<![\w.]){re.escape(k)}(?![\w(])", message)]
    return named[0] if len(named) == 1 else None
