"""What several subcommands share: finding the shipped diagram, reading ``--set`` options."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from blocks.cli.main import UsageError
from blocks.engine.scoped_names import is_scoped_name

#: The diagram ``blocks run`` runs when none is given.
DEFAULT_DIAGRAM = "figure1.yaml"


def shipped_diagram(name: str = DEFAULT_DIAGRAM) -> Path:
    """A diagram shipped with the package (``blocks.diagrams``), or from a source checkout."""
    try:
        candidate = resources.files("blocks.diagrams").joinpath(name)
        if candidate.is_file():
            return Path(str(candidate))
    except (ModuleNotFoundError, TypeError):
        pass
    checkout = Path(__file__).resolve().parents[2] / "diagrams" / name
    if checkout.is_file():
        return checkout
    raise UsageError(f"the shipped diagram {name} is not installed; give a diagram file")


def default_diagram(name: str = DEFAULT_DIAGRAM) -> Path:
    """The diagram a command runs when none is given: the working folder's ``diagrams/NAME``
    (a checkout, where the user edits it), else the copy shipped with the package."""
    local = Path("diagrams") / name
    return local if local.is_file() else shipped_diagram(name)


def parse_sets(items: list[str] | None) -> dict[str, str]:
    """``["k=5", "arm.m1=2"]`` as ``{"k": "5", "arm.m1": "2"}``; UsageError for other shapes.

    A name inside a subsystem is scoped: ``controller.impedance.M=2``, ``controller.Kp=40``.
    """
    result: dict[str, str] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            raise UsageError(f"--set {item!r}: write NAME=VALUE or BLOCK.PARAM=VALUE")
        if not is_scoped_name(name):
            raise UsageError(
                f"--set {item!r}: {name!r} is not NAME, BLOCK.PARAM or SUBSYSTEM.BLOCK.PARAM"
            )
        result[name] = value.strip()
    return result


def unresolved_note(unresolved: list[str]) -> str:
    """What a command that runs no code says about the ``module:function`` it did not import."""
    if not unresolved:
        return ""
    lines = [f"not imported (no code was run; `blocks run` imports them): {len(unresolved)}"]
    return "\n".join([*lines, *(f"  {u}" for u in unresolved)])


def add_diagram_argument(parser, *, optional: bool = False) -> None:
    if optional:
        parser.add_argument(
            "diagram",
            nargs="?",
            help=f"the diagram file (YAML); default: the shipped {DEFAULT_DIAGRAM}",
        )
    else:
        parser.add_argument("diagram", help="the diagram file (YAML)")
    parser.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a parameter (NAME=VALUE) or a block parameter (BLOCK.PARAM=VALUE; "
        "inside a subsystem SUBSYSTEM.BLOCK.PARAM, a subsystem's own SUBSYSTEM.PARAM); "
        "repeatable; VALUE is YAML: 5, [1, 2], 'k * 2'",
    )


def results_folder(path: str, hint: str) -> Path:
    """``path`` as a folder that holds a run's results; UsageError (ending in ``hint``) if not."""
    from blocks.engine.results import holds_results

    folder = Path(path)
    if not folder.is_dir():
        raise UsageError(f"{folder}: no such folder; {hint}")
    if not holds_results(folder):
        raise UsageError(f"{folder} holds no results.npz nor rows files: {hint}")
    return folder


def output_folder(path: Path, option: str, given: Path | None = None, *, make: bool = True) -> Path:
    """``path`` as a writable folder, made if missing; UsageError naming ``option`` if not.

    Checked before the work starts, so that a long run is not lost to a typo in ``--out``.
    With ``make=False`` nothing is made: only what exists is checked (a command that
    writes nothing when it fails makes its folder when it writes).
    """
    given = path if given is None else given
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        what = "it" if existing == given else str(existing)
        raise UsageError(f"{option} {given}: {what} is a file, not a folder")
    if make:
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            message = f"cannot make the folder {path}: {exc.strerror}"
            raise UsageError(f"{option} {given}: {message}") from None
        existing = path
    if not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {given}: the folder {existing} is not writable")
    return path


def output_file(path: Path, option: str, *, make: bool = True) -> Path:
    """``path`` as a file that can be written (its folder made if missing), else UsageError."""
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a folder; give a file name")
    output_folder(path.parent, option, given=path, make=make)
    return path


def write_output(path: Path, data: bytes, option: str) -> Path:
    """Write an output file atomically; UsageError naming ``option`` if the system refuses."""
    from blocks.engine.results import write_atomic

    output_file(path, option)
    try:
        return write_atomic(path, data)
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot write it: {exc.strerror}") from None
