"""A plugin subcommand for the tests: ``blocks hello NAME``."""

from __future__ import annotations


def add_parser(subparsers):
    parser = subparsers.add_parser("hello", help="say hello")
    parser.add_argument("name")
    parser.set_defaults(handler=lambda args: print(f"hello {args.name}") or 0)
    return parser
