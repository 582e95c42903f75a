"""What ``blocks tune`` and ``blocks fit`` share: the varied parameters from the file and the
flags, the study, and the new diagram file written with the values found."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from blocks.cli.common import (
    add_diagram_argument,
    output_file,
    output_folder,
    parse_sets,
    write_output,
)
from blocks.cli.main import UsageError
from blocks.design.spec import Varied

#: The runs a tuning or a fit takes, as ``auto`` weighs compiling (Figure 1's studies: 9 to 12).
EXPECTED_RUNS = 10

#: The suffix of the new diagram file of each command.
SUFFIX = {"tune": "tuned", "fit": "fitted"}


def add_study_arguments(parser: argparse.ArgumentParser, command: str, default_out: str) -> None:
    """The arguments both commands take: the diagram, --set, --param, the outputs, the engine."""
    add_diagram_argument(parser)
    parser.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        help=f"the {SUFFIX[command]} diagram file (default: DIAGRAM's name with "
        f".{SUFFIX[command]}.yaml, "
        "beside it, so that its relative paths still hold)",
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        default=default_out,
        help=f"the report's folder: report.json, history.csv, cost.png, before_after.png "
        f"(default: ./{default_out})",
    )
    parser.add_argument("--duration", type=float, metavar="S", help="the runs' simulated time")
    parser.add_argument(
        "--engine",
        choices=("auto", "compiled", "python"),
        default="auto",
        help="how the runs with sensitivities run: compiled (numba), python, or auto (compiled "
        "when compiling pays)",
    )
    parser.add_argument("--no-plots", action="store_true", help="write no figures")


def parse_varied(
    items: Sequence[str] | None, option: str, *, bounds_required: bool
) -> list[Varied]:
    """``--param NAME=LOWER:UPPER`` (tune) or ``NAME=START``, ``NAME=START:LOWER:UPPER`` (fit)."""
    out = []
    for item in items or []:
        name, sep, value = item.partition("=")
        parts = value.split(":") if sep else []
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            numbers = []
        if bounds_required and len(numbers) == 2:
            out.append(Varied(name.strip(), numbers[0], numbers[1], None, option))
        elif not bounds_required and len(numbers) in (1, 3):
            lower, upper = (numbers[1], numbers[2]) if len(numbers) == 3 else (-math.inf, math.inf)
            out.append(Varied(name.strip(), lower, upper, numbers[0], option))
        else:
            shape = "LOWER:UPPER" if bounds_required else "START or NAME=START:LOWER:UPPER"
            raise UsageError(f"{option} {item!r}: write NAME={shape} (numbers)")
        if any(n != n for n in numbers):
            raise UsageError(f"{option} {item!r}: NaN is not a number to start from or bound by")
    return out


def merged(from_file: Sequence[Varied], from_flags: Sequence[Varied]) -> list[Varied]:
    """The file's varied parameters, each replaced by a flag of the same name; new ones after."""
    flags = {v.name: v for v in from_flags}
    out = [flags.pop(v.name, v) for v in from_file]
    return out + list(flags.values())


def load(args: argparse.Namespace) -> tuple[Any, dict[str, str]]:
    """The diagram file of ``args`` loaded with its ``--set`` overrides and ``--duration``."""
    from blocks.diagram_file import load_diagram

    sets = parse_sets(args.set)
    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise UsageError(f"--duration {args.duration}: give a positive number of seconds")
    return load_diagram(args.diagram, overrides=sets, duration=args.duration), sets


def study(
    file: Any, varied: Sequence[Varied], sets: dict[str, str], engine: str, record: Sequence[str]
) -> Any:
    """The Sensitivities of the varied parameters (file parameters followed to their blocks),
    recording the signals ``record`` alone (what the study reads)."""
    from blocks.design.file_parameters import file_parameters
    from blocks.design.sensitivity import Sensitivities

    parameters = file_parameters(file, [v.name for v in varied], sets)
    return Sensitivities(
        file.diagram,
        parameters,
        base_step=file.base_step,
        engine=engine,
        record=record,
        expected_runs=EXPECTED_RUNS,
    )


def duration_of(file: Any, section_duration: float | None, args: argparse.Namespace) -> float:
    duration = args.duration or section_duration or file.duration
    if duration is None:
        raise UsageError(f"{file.path} gives no duration: give --duration S")
    return float(duration)


def output_path(args: argparse.Namespace, command: str) -> Path:
    """The new diagram file's path (checked writable before the work starts)."""
    source = Path(args.diagram)
    default = source.with_name(f"{source.stem}.{SUFFIX[command]}.yaml")
    path = Path(args.output) if args.output else default
    if path.resolve() == source.resolve():
        raise UsageError(f"-o {path}: that is the diagram itself; give another file")
    return output_file(path, "-o", make=False)


def write_diagram(
    file: Any, parameters: Sequence[Any], values: Sequence[float], sets: dict[str, str], path: Path
) -> tuple[Path, list[str]]:
    """The diagram file with ``values`` written in (and the numbers of ``--set``, so that it
    runs as the study did), loaded again to check it, then written. Returns its path and the
    ``--set`` options that could not be written in (not a number: they are to be given again).
    """
    from blocks.design.file_edit import value_paths, with_values
    from blocks.design.parameters import Parameter, Target
    from blocks.diagram_file import load_text
    from blocks.engine.scoped_names import owner_and_member

    source = Path(file.path)
    text = source.read_text(encoding="utf-8")
    edits = []
    varied = {p.name for p in parameters}
    left: list[str] = []
    for name, raw in sets.items():
        try:
            number = float(raw)
        except ValueError:
            number = None
        block, key = owner_and_member(name)
        if name in varied:
            continue
        if number is None or "." in block:
            left.append(f"{name}={raw}")
            continue
        target = Parameter(name, (Target(block, key),)) if block else Parameter(name, ())
        edits += [(where, number) for where in value_paths(target, file.parameters)]
    edits += [
        (where, float(value))
        for parameter, value in zip(parameters, values, strict=True)
        for where in value_paths(parameter, file.parameters)
    ]
    new = with_values(text, str(source), edits)
    load_text(new, str(path), folder=source.parent, overrides=_left(left))  # it loads
    return write_output(path, new.encode("utf-8"), "-o"), left


def _left(items: list[str]) -> dict[str, str]:
    return dict(item.split("=", 1) for item in items)


@dataclass
class Setup:
    """What a command has once its arguments are read: the loaded file, its section, the varied
    parameters, where it writes, and the CPU time it started at."""

    started: float
    out: Path
    target: Path
    file: Any
    sets: dict[str, str]
    spec: Any
    varied: list[Varied]

    def starts(self, nominal: Sequence[float]) -> Any:
        """Each varied parameter's start: its own, else its value in the file."""
        import numpy as np

        return np.array(
            [
                v.start if v.start is not None else x
                for v, x in zip(self.varied, nominal, strict=True)
            ]
        )


def setup(args: argparse.Namespace, command: str, example: str) -> Setup:
    """Check the outputs, load the file, merge the section's parameters with ``--param``.

    ``example`` is the shape of ``--param`` (``NAME=LOWER:UPPER``), said when none is given.
    """
    import time

    started = time.process_time()
    out = output_folder(Path(args.out), "--out", make=False)
    target = output_path(args, command)
    file, sets = load(args)
    spec = getattr(file, command)
    flags = parse_varied(args.param, "--param", bounds_required=command == "tune")
    varied = merged(spec.parameters if spec else (), flags)
    if not varied:
        raise UsageError(
            f"{file.path} has no {command}: section: name what to {command} with --param {example}"
        )
    return Setup(started, out, target, file, sets, spec, varied)


def finish(setup: Setup, study: Any, values: Sequence[float], what: str, write_report: Any) -> None:
    """Write the new diagram and the report (``write_report(folder, cpu seconds, diagram,
    --set options not written in)``), and say where they are."""
    import time

    written, left = write_diagram(setup.file, study.parameters, values, setup.sets, setup.target)
    output_folder(setup.out, "--out")
    write_report(setup.out, time.process_time() - setup.started, written, left)
    print(f"{what} diagram: {written}")
    if left:
        print(f"  (give again: --set {' --set '.join(left)})")
    print(f"report: {setup.out}")
