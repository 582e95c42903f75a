"""The generated parts of the docs: the block reference and the YAML reference's block types.

Both come from the registry's metadata (constructor signatures and docstrings),
the same that ``blocks list`` prints. ``python -m blocks.diagram_file.reference``
rewrites ``docs/blocks-reference.md`` and the generated section of
``docs/yaml-reference.md``; a test checks that the committed files are current.
"""

from __future__ import annotations

import sys
from pathlib import Path

BEGIN = "<!-- BEGIN GENERATED: block types (python -m blocks.diagram_file.reference) -->"
END = "<!-- END GENERATED: block types -->"


def blocks_reference() -> str:
    """The whole of docs/blocks-reference.md."""
    from blocks.cli.list_types import blocks_markdown
    from blocks.library.registry import block_types

    return blocks_markdown(list(block_types()))


def block_types_section() -> str:
    """The table of block types and their parameter keys, for the YAML reference."""
    from blocks.library.registry import block_types, describe

    lines = [
        BEGIN,
        "",
        "| type | parameters (**required**) | what it is |",
        "| --- | --- | --- |",
    ]
    for name in block_types():
        info = describe(name)
        params = ", ".join(
            f"**`{p.name}`**" if p.required else f"`{p.name}`" for p in info.parameters
        )
        summary = info.summary.replace("|", "\\|")
        anchor = name.replace("_", "-")
        lines.append(f"| [`{name}`](blocks-reference.md#{anchor}) | {params} | {summary} |")
    lines += ["", END]
    return "\n".join(lines)


def with_section(page: str, section: str) -> str:
    """``page`` with its generated section replaced by ``section``."""
    start, stop = page.index(BEGIN), page.index(END) + len(END)
    return page[:start] + section + page[stop:]


def main(argv: list[str] | None = None) -> int:
    docs = Path(argv[0]) if argv else Path(__file__).resolve().parents[2] / "docs"
    (docs / "blocks-reference.md").write_text(blocks_reference(), encoding="utf-8")
    yaml_page = docs / "yaml-reference.md"
    text = yaml_page.read_text(encoding="utf-8")
    yaml_page.write_text(with_section(text, block_types_section()), encoding="utf-8")
    print(f"wrote {docs / 'blocks-reference.md'} and the block types of {yaml_page}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
