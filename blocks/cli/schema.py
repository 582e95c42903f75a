"""``blocks schema``: print the JSON Schema of diagram files (for editors and other tools)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from blocks.cli.main import EXIT_OK


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "schema",
        help="print the JSON Schema of diagram files",
        description="Print the JSON Schema that defines diagram files (the one the loader "
        "uses). Save it and point your editor's YAML support at it: "
        "`blocks schema > diagram.schema.json`.",
    )
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.diagram_file.schema import diagram_schema

    sys.stdout.write(json.dumps(diagram_schema(), indent=2) + "\n")
    return EXIT_OK
