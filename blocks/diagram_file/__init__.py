"""Diagram files: YAML text <-> :class:`~blocks.engine.diagram.Diagram` (docs/yaml-reference.md).

This front end only maps text to the block library's constructors; the format
itself is defined by the JSON Schema ``blocks/schema/diagram.schema.json``.
"""

from blocks.diagram_file.loader import DiagramFile, load_diagram, load_text
from blocks.diagram_file.problems import DiagramFileError
from blocks.diagram_file.subsystems import load_subsystem

__all__ = ["DiagramFile", "DiagramFileError", "load_diagram", "load_subsystem", "load_text"]
