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
    """The whole of docs/blocks-reference.md: the block types, then the shipped subsystems."""
    from blocks.cli.list_types import blocks_markdown
    from blocks.library.registry import block_types

    return blocks_markdown(list(block_types())).rstrip("\n") + "\n\n" + components_section()


def shipped_components() -> list[Path]:
    """The subsystem files shipped with the package (``diagrams/components/``)."""
    from importlib import resources

    try:
        folder = Path(str(resources.files("blocks.diagrams").joinpath("components")))
    except (ModuleNotFoundError, TypeError):
        folder = Path(__file__).resolve().parents[2] / "diagrams" / "components"
    if not folder.is_dir():  # a source checkout
        folder = Path(__file__).resolve().parents[2] / "diagrams" / "components"
    return sorted(folder.glob("*.yaml"))


def components_section() -> str:
    """The shipped subsystem files: what each is, its parameters and defaults, its ports."""
    from blocks.diagram_file.locate import read_source
    from blocks.diagram_file.subsystems import load_subsystem

    lines = [
        "## Shipped subsystems",
        "",
        "Subsystem files shipped in `diagrams/components/` (the package's `blocks/diagrams/"
        "components/`), used as a block of `type: subsystem` with `file:` (see "
        "[subsystems](yaml-reference.md#subsystems)); `parameters:` of the block replace "
        "the defaults.",
    ]
    for path in shipped_components():
        sub = load_subsystem(path, resolve_code=False)
        data = read_source(path.read_text(encoding="utf-8"), path.name)[0].data
        lines += ["", f"### `components/{path.name}`", ""]
        description = " ".join(str(data.get("description", "")).split())
        if description:
            lines += [description, ""]
        lines += ["| parameter | default |", "| --- | --- |"]
        for name, raw in (data.get("parameters") or {}).items():
            default = "(none: pass it)" if raw is None else f"`{raw}`"
            lines.append(f"| `{name}` | {default} |")
        lines += ["", "| port | width | unit |", "| --- | --- | --- |"]
        for kind, ports in (("in", sub.input_ports), ("out", sub.output_ports)):
            lines += [f"| {kind} `{p.name}` | {p.width} | {p.unit or ''} |" for p in ports]
        lines += ["", f"Inside: {', '.join(f'`{n}`' for n in sub.diagram.blocks)}."]
    return "\n".join(lines) + "\n"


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
