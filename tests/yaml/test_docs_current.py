"""The generated docs (block reference, the YAML reference's block types) match the registry."""

from __future__ import annotations

from pathlib import Path

from blocks.diagram_file.reference import block_types_section, blocks_reference, with_section

DOCS = Path(__file__).resolve().parents[2] / "docs"
REGENERATE = "regenerate with `python -m blocks.diagram_file.reference`"


def test_blocks_reference_is_current():
    assert (DOCS / "blocks-reference.md").read_text() == blocks_reference(), REGENERATE


def test_yaml_reference_block_types_are_current():
    text = (DOCS / "yaml-reference.md").read_text()
    assert with_section(text, block_types_section()) == text, REGENERATE


def test_every_top_level_key_of_the_schema_is_documented():
    from blocks.diagram_file.schema import diagram_schema

    text = (DOCS / "yaml-reference.md").read_text()
    for key in diagram_schema()["properties"]:
        assert f"| `{key}` |" in text, key
