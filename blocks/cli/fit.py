"""``blocks fit``: estimate parameters so that the run's signals match measured ones.

The measured data are a .csv or .npz table as ``from_file`` reads them (a time
column or array, and signal columns): ``--data FILE`` (relative to the working
folder) or the file's ``fit: data:`` (relative to the diagram's folder). Which
signal component matches which column, the parameters and their starts and
bounds come from the file's ``fit:`` section (docs/yaml-reference.md#fit) and the
flags. Prints each run's cost on stderr, then each estimate with its standard
error and confidence interval; writes the fitted diagram (comments kept) and a
report folder. Exit 0 when the fit ran, 2 for a mistake, 1 when a run failed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from blocks.cli.design_files import add_study_arguments, duration_of, finish, setup, study
from blocks.cli.main import EXIT_OK, UsageError


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "fit",
        help="fit parameters to measured signals: least squares, confidence intervals",
        description="Estimate DIAGRAM's parameters so that its recorded signals match measured "
        "ones (a .csv or .npz as from_file reads them), by least squares with the exact "
        "Jacobian of the run's sensitivities; confidence intervals from sigma^2 (J^T J)^-1. "
        "The file's fit: section says what; the flags replace or add to it. Writes the fitted "
        "diagram (its comments kept) and a report folder.",
    )
    add_study_arguments(parser, "fit", "fit")
    parser.add_argument("--data", metavar="FILE", help="the measured data (.csv or .npz)")
    parser.add_argument(
        "--param",
        action="append",
        metavar="NAME=START[:LOWER:UPPER]",
        help="a fitted parameter (a parameter's name or block.param), its start and bounds; "
        "replaces the section's entry of that name (repeatable)",
    )
    parser.add_argument(
        "--signal",
        action="append",
        metavar="SIGNAL=COLUMN",
        help="a fitted signal component block.port[i] and the data's column it is compared "
        "with; given, they replace the section's (repeatable)",
    )
    parser.add_argument("--time", metavar="NAME", help="the data's time column (default t)")
    parser.add_argument("--level", type=float, help="confidence level (default 0.95)")
    parser.add_argument("--max-runs", type=int, metavar="N", help="runs at most (default 100)")
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.design.fit import fit
    from blocks.design.spec import LEVEL, MAX_RUNS, TIME

    ready = setup(args, "fit", "NAME=START")
    file, spec = ready.file, ready.spec
    given = args.signal is not None
    pairs = _signals(args.signal) if given else (list(spec.signals) if spec else [])
    if not pairs:
        raise UsageError("name the fitted signals: --signal block.port[i]=COLUMN, or fit: signals:")
    data = args.data or (spec.data if spec else None)
    if not data:
        raise UsageError("give the measured data: --data FILE, or fit: data: FILE")
    level = args.level if args.level is not None else (spec.level if spec else LEVEL)
    measured = _measured(Path(data), pairs, args.time or (spec.time if spec else TIME), file)
    runs = study(file, ready.varied, ready.sets, args.engine, [m.signal for m in measured])
    result = fit(
        runs,
        duration_of(file, spec.duration if spec else None, args),
        measured,
        start=ready.starts(runs.nominal),
        lower=[v.lower for v in ready.varied],
        upper=[v.upper for v in ready.varied],
        level=level,
        max_runs=args.max_runs or (spec.max_runs if spec else MAX_RUNS),
        progress=lambda line: print(f"blocks fit: {line}", file=sys.stderr),
    )
    costs = f"cost {result.cost_start:.6g} -> {result.cost:.6g}"
    print(f"{result.message} ({result.runs} runs, {costs})")
    percent = f"{100 * result.level:g} %"
    for j, name in enumerate(result.names):
        lo, hi = result.interval[j]
        value, error, begin = result.values[j], result.standard_errors[j], result.start[j]
        print(
            f"  {name} = {value:.10g} ± {error:.4g} ({percent} interval {lo:.6g} .. {hi:.6g}; "
            f"start {begin:.6g})"
        )

    def write_report(out: Path, cpu: float, written: Path, left: list[str]) -> None:
        _report(out, args, result, measured, str(data), cpu, written, left)

    finish(ready, runs, result.values, "fitted", write_report)
    return EXIT_OK


def _signals(items: list[str]) -> list[tuple[str, str]]:
    out = []
    for item in items:
        signal, sep, column = item.partition("=")
        if not sep or not signal.strip() or not column.strip():
            raise UsageError(f"--signal {item!r}: write block.port[i]=COLUMN")
        name, _, rest = signal.strip().partition("[")
        out.append(
            (
                f"{name}[{int(rest.rstrip(']')) if rest.rstrip(']').isdigit() else 0}]",
                column.strip(),
            )
        )
    return out


def _measured(path: Path, pairs: list[tuple[str, str]], time_name: str, file: Any) -> list[Any]:
    """The measured signals, read as from_file reads a table; a mistake names the file."""
    from blocks.design.fit import Measured
    from blocks.diagram_file.sweep_section import signal_problem
    from blocks.errors import DiagramError, ParameterError
    from blocks.library.from_file import read_table

    columns = [column for _, column in pairs]
    try:
        times, values, _names = read_table(path, columns, time_name)
    except ParameterError as exc:
        message = exc.message.removeprefix("from_file: ")
        raise DiagramError(f"the measured data: {message}", location=str(path)) from None
    out = []
    for k, (ref, column) in enumerate(pairs):
        signal, _, rest = ref.partition("[")
        component = int(rest.rstrip("]"))
        problem = signal_problem(signal, component, file.diagram)
        if problem:
            raise DiagramError(f"fitted signal {ref}: {problem}", location="--signal")
        out.append(Measured(signal, component, times, values[:, k], column))
    return out


def _report(
    out: Path,
    args: argparse.Namespace,
    result: Any,
    measured: list[Any],
    data: str,
    cpu: float,
    written: Path,
    left: list[str],
) -> None:
    from blocks.design import report

    names = list(result.names)
    fields = {
        "diagram": str(args.diagram),
        "fitted_diagram": str(written),
        "data": data,
        "signals": {m.name: m.label for m in measured},
        "message": result.message,
        "level": result.level,
        "parameters": {
            n: {
                "start": float(result.start[j]),
                "fitted": float(result.values[j]),
                "standard_error": float(result.standard_errors[j]),
                "interval": [float(v) for v in result.interval[j]],
            }
            for j, n in enumerate(names)
        },
        "covariance": result.covariance,
        "sigma": result.sigma,
        "residuals": result.residuals,
        "cost": {"start": result.cost_start, "fitted": result.cost},
    }
    report.write_summary(
        out, "fit", names, result.history, fields, runs=result.runs, cpu=cpu, not_written=left
    )
    if args.no_plots:
        return
    report.cost_figure(out, result.history, "least squares cost")
    report.before_after_figure(
        out,
        [(m.signal, m.component) for m in measured],
        result.start_run,
        result.run,
        "measured (dots), start (dashed) and fitted (solid)",
        data=[(m.t, m.values) for m in measured],
    )
