"""An FMU's model description, read from the archive alone and validated, in linear time.

Reading it runs nothing of the FMU: only ``modelDescription.xml`` is read from
the zip (nothing is unpacked, no binary is loaded). A hostile description is
bounded: the XML may hold at most :data:`MAX_VARIABLES` variables (counted
while streaming, before it is parsed into objects) and
:data:`MAX_DESCRIPTION_BYTES` bytes. Validation is FMPy's (XML schema, unique
names, model structure, start values, causality and variability, units)
without its variable-name parser (a few ms per name), which
:mod:`fmu.names` replaces with a regular expression.
"""

from __future__ import annotations

import zipfile

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ValidationError
from lxml import etree

from fmu.errors import FMUFileError
from fmu.names import LISTED, name_problems

#: Most variables a model description may declare (a hostile FMU cannot make `check` slow).
MAX_VARIABLES = 100_000
#: Most bytes modelDescription.xml may have, uncompressed (256 MiB).
MAX_DESCRIPTION_BYTES = 256 << 20
_MEMBER = "modelDescription.xml"


def load_description(
    path: str, label: str, *, max_variables: int = MAX_VARIABLES
) -> ModelDescription:
    """The validated model description of the FMU at ``path`` (``label`` names it in errors)."""
    count_variables(path, label, max_variables)
    try:
        md = read_model_description(
            str(path), validate=True, validate_variable_names=False, validate_model_structure=True
        )
    except ValidationError as exc:
        raise FMUFileError(label, f"invalid model description: {_listed(exc.problems)}") from exc
    except Exception as exc:  # lxml, attribute or reference errors of a malformed description
        raise FMUFileError(label, f"cannot read modelDescription.xml: {exc}") from exc
    problems = name_problems((v.name for v in md.modelVariables), md.variableNamingConvention)
    if problems:
        raise FMUFileError(label, f"invalid model description: {_listed(problems)}")
    return md


def count_variables(path: str, label: str, max_variables: int = MAX_VARIABLES) -> int:
    """The number of variables the description declares; FMUFileError beyond ``max_variables``.

    Streams the XML and stops at the first variable over the limit.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            try:
                info = archive.getinfo(_MEMBER)
            except KeyError as exc:
                raise FMUFileError(label, "has no modelDescription.xml") from exc
            if info.file_size > MAX_DESCRIPTION_BYTES:
                raise FMUFileError(
                    label,
                    f"modelDescription.xml has {info.file_size} bytes, more than "
                    f"{MAX_DESCRIPTION_BYTES}",
                )
            with archive.open(info) as xml:
                return _count(xml, label, max_variables)
    except (zipfile.BadZipFile, OSError) as exc:
        raise FMUFileError(label, f"cannot read modelDescription.xml: {exc}") from exc


def _count(xml, label: str, max_variables: int) -> int:
    count = 0
    depth = 0
    inside = False
    try:
        for event, element in etree.iterparse(xml, events=("start", "end"), resolve_entities=False):
            if event == "start":
                depth += 1
                if depth == 2 and element.tag == "ModelVariables":
                    inside = True
                elif depth == 3 and inside:
                    count += 1
                    if count > max_variables:
                        raise FMUFileError(
                            label,
                            f"declares more than {max_variables} variables (the limit of the "
                            "fmu block); refusing to read it",
                        )
            else:
                depth -= 1
                if depth == 1:
                    inside = False
                if depth <= 2:  # keep memory flat: drop what was read
                    element.clear()
    except etree.XMLSyntaxError as exc:
        raise FMUFileError(label, f"modelDescription.xml is not well-formed XML: {exc}") from exc
    return count


def _listed(problems) -> str:
    problems = list(problems)
    return "; ".join(problems[:LISTED]) + (" ..." if len(problems) > LISTED else "")
