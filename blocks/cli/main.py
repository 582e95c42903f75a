"""The ``blocks`` command: parse the command line, call one library function, set the exit code.

Exit codes: 0 success; 1 a run failed (its partial results are saved);
2 a usage mistake or a mistake in a diagram file (``FILE:LINE:COLUMN: message``,
no traceback); 130 a run stopped by Ctrl-C and 143 by SIGTERM (its results so far
are saved).

Subcommands live in small modules imported when the parser is built; their
heavy dependencies (numpy, matplotlib, python-control) are imported only by
the handler that runs. Other packages add subcommands through the entry-point
group ``blocks.commands``: each entry point names a module with
``add_parser(subparsers)`` that registers its parser and sets ``handler``.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
import warnings
from importlib.metadata import entry_points

EXIT_OK, EXIT_RUN_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_TERMINATED = 143  # 128 + SIGTERM, as a shell reports it

#: Entry-point group of plugin subcommands (modules with ``add_parser(subparsers)``).
COMMANDS_GROUP = "blocks.commands"

_BUILTIN = (
    "blocks.cli.run",
    "blocks.cli.check",
    "blocks.cli.show",
    "blocks.cli.list_types",
    "blocks.cli.plot",
    "blocks.cli.export",
    "blocks.cli.report",
    "blocks.cli.schema",
    "blocks.cli.sweep",
    "blocks.cli.codegen",
    "blocks.cli.tune",
    "blocks.cli.fit",
)


class UsageError(Exception):
    """A command-line mistake found after parsing (exit code 2)."""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``blocks`` and all its subcommands (built-in, analyze, plugins)."""
    from blocks import __version__

    parser = argparse.ArgumentParser(
        prog="blocks",
        description="Block diagrams for control systems: simulate, check, show and plot "
        "diagrams written in YAML.",
        epilog="Run `blocks COMMAND --help` for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"blocks {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _BUILTIN:
        importlib.import_module(name).add_parser(subparsers)
    if importlib.util.find_spec("blocks.cli.analyze") is not None:
        _add_plugin(subparsers, "blocks.cli.analyze", "analyze")
    for entry in entry_points(group=COMMANDS_GROUP):
        _add_plugin(subparsers, entry.value, entry.name)
    return parser


def _add_plugin(subparsers: argparse._SubParsersAction, module_name: str, name: str) -> None:
    try:
        module = importlib.import_module(module_name.partition(":")[0])
        module.add_parser(subparsers)
    except Exception as exc:  # a broken plugin must not break the other commands
        warnings.warn(f"command {name!r} ({module_name}) is unavailable: {exc}", stacklevel=2)


def main(argv: list[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    from blocks.errors import BlocksError, DiagramError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage mistake (2)
        return int(exc.code or 0)
    handler = getattr(args, "handler", None)
    if handler is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return int(handler(args))
    except UsageError as exc:
        print(f"blocks {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except DiagramError as exc:
        report_diagram_error(exc)
        return EXIT_USAGE
    except BlocksError as exc:
        print(f"blocks {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt:
        print("blocks: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `blocks list | head`
        return EXIT_OK


def report_diagram_error(exc: Exception) -> None:
    """Print a diagram error: one ``FILE:LINE:COLUMN: message`` line per mistake."""
    from blocks.errors import DiagramError

    errors = getattr(exc, "errors", None) or [exc]
    for error in errors:
        text = DiagramError.__str__(error) if isinstance(error, DiagramError) else str(error)
        if not getattr(error, "location", None):
            text = f"error: {text}"
        print(text, file=sys.stderr)
    if len(errors) > 1:
        print(f"{len(errors)} errors", file=sys.stderr)
